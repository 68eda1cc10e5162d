"""Shared node runtime for the grasping graph: the interface contract (topic names, QoS), parameter declaration with ranges, diagnostics and the main() pattern."""
