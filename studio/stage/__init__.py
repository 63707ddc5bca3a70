"""What a tab draws and plays: the scene's bodies, the camera, the playback clock and its music."""
