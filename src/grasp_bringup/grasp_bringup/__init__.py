"""Bring-up of the grasping graph: graph runner, MCAP bag tools (record, play, info, plot, recover), graph descriptions and parameter files, and the one-click demo."""
