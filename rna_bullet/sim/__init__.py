"""The PyBullet side: the physics world, the robot and its lidar.

PyBullet prints its build time on stderr when it is first imported; that line
is kept out of the command line's output (errors there are one line).
"""

import os
import sys


def _import_pybullet_quietly():
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (e.g. captured): import as is
        import pybullet

        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, fd)
        os.close(saved)


_import_pybullet_quietly()
