"""Faster-than-real-time evaluation of the grasp laws: the closed-loop harness, the thesis scenarios and the Monte Carlo run, outcome classes, tables and figures (``grasp_eval``)."""
