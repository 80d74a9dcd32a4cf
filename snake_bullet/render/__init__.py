"""Pictures of a body: offscreen frames, GIFs and camera geometry."""
