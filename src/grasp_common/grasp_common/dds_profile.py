"""The project's Fast DDS participant profiles, used unless the user configured Fast DDS.

Two settings differ from Fast DDS' defaults (the XML files say why and how it was measured):

* more announcements at start-up and one a second, so a participant that missed another's
  first announcement finds it within about 1 s instead of 3 s;
* UDP only: no shared-memory transport, whose writers wait 1 s per message on the port of
  a peer that was killed or stopped while it held the port's lock, stalling the writer's
  whole process.

:func:`use_project_profile` points Fast DDS at ``config/fastdds_profile.xml`` through
``FASTRTPS_DEFAULT_PROFILES_FILE`` before the first participant is created. With
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (and no ``ROS_STATIC_PEERS``) it uses
``config/fastdds_localhost.xml`` instead and sets the range to ``SYSTEM_DEFAULT``, because
rmw_fastrtps implements LOCALHOST by adding its own shared-memory transport to any profile;
the profile restricts discovery and data to 127.0.0.1 itself, so the process still talks to
exactly the LOCALHOST participants of this machine. The user's own configuration wins: a
profiles file named by ``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE``,
a ``DEFAULT_FASTRTPS_PROFILES.xml`` in the working directory, or another RMW
(``RMW_IMPLEMENTATION``); ``GRASP_FASTDDS_PROFILE=0`` turns the profiles off.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

CONFIG = Path(__file__).resolve().parent / "config"
PROFILE = CONFIG / "fastdds_profile.xml"
LOCALHOST_PROFILE = CONFIG / "fastdds_localhost.xml"
PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"
USER_SETTINGS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
DEFAULT_FILE = "DEFAULT_FASTRTPS_PROFILES.xml"
SWITCH = "GRASP_FASTDDS_PROFILE"


def use_project_profile(
    environ: MutableMapping[str, str] | None = None, cwd: Path | None = None
) -> bool:
    """Point Fast DDS at the project's profile unless the user configured Fast DDS.

    See the module docstring; return whether it did.

    Call it before ``rclpy.init`` (the runtime's init functions do); ``environ`` defaults to
    ``os.environ``, so child processes inherit the choice (and, having a profiles file set,
    keep it).
    """
    env = os.environ if environ is None else environ
    if env.get(SWITCH, "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    inherited = env.get(PROFILES_ENV, "")
    ours = inherited in (str(PROFILE), str(LOCALHOST_PROFILE))  # set by a parent process
    if not ours and any(env.get(name) for name in USER_SETTINGS):
        return False
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("", "rmw_fastrtps_cpp"):
        return False
    if ((Path.cwd() if cwd is None else cwd) / DEFAULT_FILE).exists():
        return False
    discovery = env.get(RANGE_ENV, "").strip().upper()
    if discovery == "LOCALHOST" and not env.get("ROS_STATIC_PEERS", "").strip():
        env[PROFILES_ENV] = str(LOCALHOST_PROFILE)
        env[RANGE_ENV] = "SYSTEM_DEFAULT"
    elif discovery == "SYSTEM_DEFAULT" and inherited == str(LOCALHOST_PROFILE):
        pass  # a parent already chose the localhost profile
    else:
        env[PROFILES_ENV] = str(PROFILE)
    return True
