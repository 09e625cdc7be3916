"""OpenGL rendering of the demo (imported only by play and render, never headless)."""
