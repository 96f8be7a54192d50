"""The scene: TOML loading and validation, camera, shapes, lights and materials."""
