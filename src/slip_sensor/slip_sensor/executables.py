"""The package's node executables, each importing its node module only when it runs.

A stop that comes while the node starts ends it quietly
(:func:`grasp_common.entry.lazy_main`).
"""

from grasp_common.entry import lazy_main

slip_sensor = lazy_main("slip_sensor.sensor_node:main")
slip_filter = lazy_main("slip_sensor.filter_node:main")
