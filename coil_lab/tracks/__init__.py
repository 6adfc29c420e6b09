"""Cone tracks: the model, file formats, validation, the generator and the shipped library."""

from coil_lab.tracks.generator import GeneratorConfig, generate_track
from coil_lab.tracks.io import (
    export_fs_csv,
    import_fs_csv,
    import_original_csv,
    load_track_json,
    read_track_file,
    save_track_json,
)
from coil_lab.tracks.library import load_track, resolve_tracks, track_names, track_sets, tracks_dir
from coil_lab.tracks.model import Track, TrackError, safe_name, track_from_centre_line
from coil_lab.tracks.validate import (
    Problem,
    TrackRules,
    check_track,
    inspect_track,
    track_warnings,
    validate_track,
)

__all__ = [
    "GeneratorConfig", "Problem", "Track", "TrackError", "TrackRules", "check_track", "export_fs_csv",
    "generate_track", "import_fs_csv", "import_original_csv", "inspect_track", "load_track", "load_track_json",
    "read_track_file", "resolve_tracks", "safe_name", "save_track_json", "track_from_centre_line", "track_names",
    "track_sets", "track_warnings", "tracks_dir", "validate_track",
]
