"""The package's node executables, each importing its node module only when it runs.

A stop that comes while the node starts ends it quietly
(:func:`grasp_common.entry.lazy_main`).
"""

from grasp_common.entry import lazy_main

fsr_driver = lazy_main("fsr_driver.driver_node:main")
