"""The UI layer both programs share — the desktop app (``coil_lab.app``) and the track editor (``track_editor``).

It uses pygame (never the display itself: everything draws on a Surface you
pass in), so ``coil_lab.ui.topdown`` (the environment's headless ``rgb_array``
frames) draws with it too. Nothing in ``sim/``, ``perception/``, ``env/`` or ``agents/``
imports it. Each module is one idea, with a small API:

``camera``   — :class:`~coil_lab.ui.camera.Camera` ``(size, scale)``: ``to_screen(pts)``, ``point(x, y)``,
               ``to_world(px)``, ``fit(pts)``, ``fit_in(pts, rect)``, ``zoom(factor, about)``,
               ``pan_pixels(dx, dy)``, ``update(target, dt, lead)`` (follow with easing), ``anchor``
               (the screen point the centre is drawn at); :func:`~coil_lab.ui.camera.nice_length` (1-2-5).
``palette``  — :data:`~coil_lab.ui.palette.COLOURS` (the one colour table), ``guide_colour(i)``,
               ``driver_colour(kind, guide, taken)``; green is the guides' only.
``text``     — the UI scale (``set_scale``, ``get_scale``, ``px``), ``font(size, bold)``, cached
               ``render``/``blit``, ``blit_free`` and ``place_label`` (labels that never overlap),
               ``wrap(message, width, size)``, ``has_glyphs``. Sizes are logical (× the UI scale).
``draw``     — anti-aliased primitives: ``thick_line``, ``polyline``, ``dashed_polyline``,
               ``dotted_polyline``, ``disc``, ``ring``, ``polygon``, ``arrow``, ``panel``,
               ``translucent_polygon``.
``track``    — :class:`~coil_lab.ui.track.TrackGeometry`, :class:`~coil_lab.ui.track.GroundPainter`
               (asphalt, grid, boundary lines, start line; cached), ``draw_cones(surf, pts, left, radius,
               seen=, dim_unseen=, rings=)``, ``cone_radius_px``, ``draw_grid``, ``draw_start_line``,
               ``draw_scale_bar``.
``car``      — ``draw_car(surf, cam, pose, spec, steering_deg, colour, alpha=, crashed=)`` (returns its
               screen box, for a label), ``front_axle``, ``car_outline``.
``keymap``   — :class:`~coil_lab.ui.keymap.KeyMap`: ``add(name, keys, help, handler, section=, when=)``,
               ``note(keys_text, help, section)`` (mouse, help only), ``dispatch(event)``, ``run(name)``,
               ``sections()`` (the help screen), ``markdown()`` (the manual's table), ``codes(name)``.
``theme``    — ``gui_theme(scale, accent)``: the pygame_gui theme at a UI scale.
``dialogs``  — ``open_file_dialog(manager, kind, start)``: lists only track files (``kind="track"``)
               or model files (``kind="model"``); ``track_file_kind(path)`` ("json" / "original" / "fs"
               / None, from the file's first bytes), ``is_track_file(path)``.
``settings`` — ``load(section)`` / ``save(section, values)``: a small JSON file in the user's config
               folder (``COIL_LAB_CONFIG_DIR`` overrides it).

Typical use::

    from coil_lab.ui import camera, text, track
    cam = camera.Camera(view.get_size(), scale=40)
    painter = track.GroundPainter()
    painter.draw(view, cam, my_track)
    track.draw_cones(view, cam.to_screen(cones), cone_is_left, track.cone_radius_px(cam, 0.15))
"""
