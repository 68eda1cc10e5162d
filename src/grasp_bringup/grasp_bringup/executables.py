"""The package's node executables and graph runner, each importing its module only when it runs.

A stop that comes while the node starts ends it quietly
(:func:`grasp_common.entry.lazy_main`).
"""

from grasp_common.entry import lazy_main

foxglove_bridge = lazy_main("grasp_bringup.foxglove_bridge:main")
grasp_graph = lazy_main("grasp_bringup.graph_runner:main")
