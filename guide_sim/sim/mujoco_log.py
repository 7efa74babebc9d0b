"""MuJoCo's warnings as Python log records: never a MUJOCO_LOG.TXT in the current directory.

MuJoCo's default warning handler prints to stdout and appends to ``MUJOCO_LOG.TXT`` in the
process's working directory, i.e. wherever the user ran guide-sim. :func:`install` replaces it
(``mujoco.set_mju_user_warning``) with the ``guide_sim.mujoco`` logger: a warning is one line
on stderr unless the application configures logging. Whether a trial's physics stayed valid
does not depend on this handler: it is read from ``MjData.warning``
(guide_sim.sim.plants.stability).
"""

from __future__ import annotations

import logging

import mujoco

LOGGER = logging.getLogger("guide_sim.mujoco")

_installed = False


def _on_warning(message: str) -> None:
    LOGGER.warning("MuJoCo: %s", " ".join(str(message).split()))


def install() -> None:
    """Route MuJoCo's warnings to LOGGER (idempotent; process-wide, as MuJoCo's handler is)."""
    global _installed
    if not _installed:
        mujoco.set_mju_user_warning(_on_warning)
        _installed = True


install()
