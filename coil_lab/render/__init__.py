"""Headless drawing on pygame surfaces (no display): the environment's ``render_mode="rgb_array"`` frames.

Drawn with the shared UI layer's camera, palette and cone drawing
(:mod:`coil_lab.ui`), so a frame looks like the app's.
"""
