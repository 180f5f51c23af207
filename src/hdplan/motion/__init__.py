"""Motion after planning: timed trajectories, physics, playback."""
