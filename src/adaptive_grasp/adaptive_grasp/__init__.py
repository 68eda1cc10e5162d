"""Minimal-force adaptive grasp control: chapter-2 backstepping and nested laws, chapter-3 switched law (3.27), baselines, supervisor flowchart, controller and supervisor nodes."""
