"""Drawing helpers on pygame surfaces (no display); the app and ``render_mode="rgb_array"`` use them."""
