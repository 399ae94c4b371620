"""Recording frames to MP4, GIF or PNG sequences (no GL: frames are numpy arrays)."""
