"""Interactive GUI pieces: camera and picking math (pure numpy) plus the app."""
