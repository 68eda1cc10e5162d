"""The package's node executables, each importing its node module only when it runs.

A stop that comes while the node starts ends it quietly
(:func:`grasp_common.entry.lazy_main`).
"""

from grasp_common.entry import lazy_main

gripper_sim = lazy_main("gripper_sim.sim_node:main")
gripper_driver = lazy_main("gripper_sim.driver_node:main")
