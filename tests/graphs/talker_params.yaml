# Parameters of the test talker (read by tests/test_graph_runner.py).
talker:
  ros__parameters:
    message: from_file
