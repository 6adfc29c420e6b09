"""The eight lessons: what each is called, where its folder is, what it opens and what it runs headless."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from coil_lab.agents.modelfile import ModelFileError, read_metadata, trained_config


@dataclass(frozen=True)
class Lesson:
    number: int
    slug: str  # folder name under lessons/
    title: str
    summary: str
    minutes: str  # class time
    display: str  # what the class needs a display for
    app: tuple[str, ...]  # the `python main.py ...` arguments that open the app in the lesson's setting
    exercise: str = "exercise.py"  # the file the student edits, in the lesson's folder
    own_model: str = ""  # the model the headless steps train: the app drives it while the shipped one is of another world

    def app_command(self) -> list[str]:
        """``app``, with ``--policy`` swapped for ``own_model`` when the shipped model is not a paper-world one."""
        argv = list(self.app)
        if self.own_model and "--policy" in argv and Path(self.own_model).exists():
            k = argv.index("--policy") + 1
            shipped = f"models/{argv[k]}.zip" if "/" not in argv[k] else argv[k]
            if world_of_model(shipped) != "paper":
                argv[k] = self.own_model
        return argv

    @property
    def folder(self) -> Path:
        return lessons_dir() / self.slug

    @property
    def exercise_path(self) -> Path:
        return self.folder / self.exercise

    @property
    def solution_path(self) -> Path:
        return self.folder / "solution" / self.exercise


def world_of_model(path: str) -> str | None:
    """The world a shipped model was trained in (:func:`~coil_lab.agents.modelfile.trained_config`), or None
    when its metadata is missing, holds no world or is refused."""
    try:
        config = trained_config(read_metadata(path))
    except ModelFileError:
        return None
    return None if config is None else config.world


def lessons_dir() -> Path:
    """The ``lessons/`` folder of the checkout (beside ``coil_lab/``), else ``./lessons``."""
    here = Path(__file__).resolve().parents[2] / "lessons"
    if here.is_dir():
        return here
    return Path.cwd() / "lessons"


LESSONS: tuple[Lesson, ...] = (
    Lesson(1, "01-drive-it-yourself", "Drive it yourself",
           "the car, the cones, a lap; the reward's three objectives felt at the wheel",
           "35 min", "yes (the app); the headless part prints the same reward split",
           ("drive", "--track", "lagoon", "--laps", "1")),
    Lesson(2, "02-what-the-car-sees", "What the car sees",
           "field of view, detected cones, spline boundaries, the 20 numbers of the observation",
           "35 min", "helpful (overlays 1-4); the headless part draws the same picture to a PNG",
           ("watch", "--policy", "guide:centre", "--track", "summit", "--time-warp", "0.5")),
    Lesson(3, "03-the-guide", "The guide",
           "the centre-path safety policy: optimal on straights, no corner cutting; your own steering rule",
           "40 min", "helpful (compare the guides as ghost cars)",
           ("compare", "guide:centre", "guide:racing", "guide:straights", "--track", "harbour")),
    Lesson(4, "04-behavioral-cloning", "Behavioral Cloning",
           "demonstrations, a Random Forest, and why a clone drifts off the states it was shown",
           "40 min", "optional (watch the clone)",
           ("compare", "bc", "guide:centre", "--track", "lagoon")),
    Lesson(5, "05-reinforcement-learning", "Reinforcement learning from scratch",
           "PPO, the reward, learning curves, what a policy does early and late",
           "45 min", "optional (watch the trained policy)",
           ("watch", "--policy", "ppo", "--track", "lagoon"), own_model="runs/lessons/05/ppo.zip"),
    Lesson(6, "06-coil", "COIL",
           "the guide's action as one more input; RL vs COIL side by side; where the agent follows the guide",
           "45 min", "helpful (the listening overlay, keys 6 and 7)",
           ("watch", "--policy", "coil", "--track", "summit"), own_model="runs/lessons/06/coil.zip"),
    Lesson(7, "07-imperfect-guides", "Imperfect guides",
           "a guide expert only on straights, a noisy guide, a random guide, two guides at once",
           "45 min", "helpful (two guides' suggestions drawn at once)",
           ("watch", "--policy", "coil", "--guides", "centre,racing", "--track", "harbour")),
    Lesson(8, "08-sim-to-robot", "From simulation to a robot",
           "lidar scans to cones, noise, the virtual robot, transfer (Table 3)",
           "45 min", "no (terminal only)",
           ()),
)


def get_lesson(number: int) -> Lesson:
    for lesson in LESSONS:
        if lesson.number == number:
            return lesson
    raise KeyError(f"there is no lesson {number}: the lessons are 1 to {len(LESSONS)} (python main.py lesson)")
