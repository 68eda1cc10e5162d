"""The package's node executables, each importing its node module only when it runs.

A stop that comes while the node starts ends it quietly
(:func:`grasp_common.entry.lazy_main`).
"""

from grasp_common.entry import lazy_main

grasp_controller = lazy_main("adaptive_grasp.controller_node:main")
grasp_supervisor = lazy_main("adaptive_grasp.supervisor_node:main")
