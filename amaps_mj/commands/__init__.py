"""One module per ``amaps-mj`` sub-command; each exposes ``register(app)``."""
