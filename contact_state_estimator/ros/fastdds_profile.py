"""The Fast DDS profile that the node's console script applies when the user has chosen none.

Fast DDS (rmw_fastrtps_cpp, Jazzy's default middleware) reads an XML profile file named by
``FASTRTPS_DEFAULT_PROFILES_FILE`` when the process creates its first participant, so the choice
must be made in the environment before ``rclpy.init``; no ROS parameter can make it.  The shipped
file, ``config/fastdds/profiles.xml``, only lengthens the writers' nack suppression (see the file
and the README).  The user's own choice always wins: a profile file of their own (the variable,
or ``DEFAULT_FASTRTPS_PROFILES.xml`` in the working directory, which Fast DDS also loads), another
middleware, or ``CONTACT_STATE_ESTIMATOR_FASTDDS_PROFILE=off``.

This module does not import rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, MutableMapping

from ..tasks.paths import task_search_dirs

PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'   #: the variable Fast DDS 2.14 reads
OPT_OUT_ENV = 'CONTACT_STATE_ESTIMATOR_FASTDDS_PROFILE'   #: 'off' (or 0, false, no): Fast DDS's defaults
OFF = ('off', '0', 'false', 'no')
#: Middlewares built on Fast DDS (an unset RMW_IMPLEMENTATION means Jazzy's default, rmw_fastrtps_cpp).
FAST_DDS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
CWD_PROFILES = 'DEFAULT_FASTRTPS_PROFILES.xml'   #: the file Fast DDS loads from the working directory
SHIPPED = Path('fastdds') / 'profiles.xml'       #: under an installed or source ``config/``


def shipped_profile() -> Path | None:
    """The installed (or source tree's) ``config/fastdds/profiles.xml``, if there is one."""
    for tasks in task_search_dirs():
        candidate = tasks.parent / SHIPPED
        if candidate.is_file():
            return candidate
    return None


def profile_to_apply(environ: Mapping[str, str], cwd: Path) -> tuple[Path | None, str]:
    """(the profile to set, or None to leave Fast DDS as configured; a line that says why)."""
    opt_out = environ.get(OPT_OUT_ENV, '')
    if opt_out.strip().lower() in OFF:
        return None, f'Fast DDS profile: none applied ({OPT_OUT_ENV}={opt_out})'
    if PROFILES_ENV in environ:
        return None, f'Fast DDS profile: yours ({PROFILES_ENV}={environ[PROFILES_ENV]})'
    rmw = environ.get('RMW_IMPLEMENTATION', '')
    if rmw not in FAST_DDS_RMWS:
        return None, f'Fast DDS profile: none applied (RMW_IMPLEMENTATION={rmw} is not Fast DDS)'
    if (cwd / CWD_PROFILES).exists():
        return None, f'Fast DDS profile: yours ({cwd / CWD_PROFILES})'
    shipped = shipped_profile()
    if shipped is None:
        return None, f'Fast DDS profile: none applied (config/{SHIPPED} not found)'
    return shipped, (f'Fast DDS profile: the shipped one ({shipped}; set {PROFILES_ENV} to use yours, or '
                     f'{OPT_OUT_ENV}=off for none)')


def apply_profile(environ: MutableMapping[str, str] | None = None, cwd: Path | None = None) -> str:
    """Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to the shipped profile unless the user chose; the reason."""
    environ = os.environ if environ is None else environ
    profile, why = profile_to_apply(environ, Path.cwd() if cwd is None else cwd)
    if profile is not None:
        environ[PROFILES_ENV] = str(profile)
    return why
