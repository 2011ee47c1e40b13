"""Where Baxter's model files are: the pinned ``example-robot-data`` package.

The package installs no importable module; its files live under
``site-packages/cmeel.prefix/share/example-robot-data``.
"""

from __future__ import annotations

import site
import sysconfig
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

from app.errors import ConfigError

EXAMPLE_ROBOT_DATA_VERSION = "6.0.0"  # the Baxter model this project is tested with


@dataclass(frozen=True)
class BaxterAssets:
    share: Path
    """The ``cmeel.prefix/share`` folder, passed as ``package_dirs`` to pinocchio."""
    urdf: Path
    srdf: Path

    @property
    def description(self) -> Path:
        return self.urdf.parent.parent


@cache
def baxter_assets() -> BaxterAssets:
    """Locate Baxter's URDF and SRDF, or fail with an install hint."""
    roots = [sysconfig.get_paths()["purelib"], *site.getsitepackages(), site.getusersitepackages()]
    for root in roots:
        share = Path(root) / "cmeel.prefix" / "share"
        desc = share / "example-robot-data" / "robots" / "baxter_description"
        urdf, srdf = desc / "urdf" / "baxter.urdf", desc / "srdf" / "baxter_manipulation.srdf"
        if urdf.is_file() and srdf.is_file():
            return BaxterAssets(share=share, urdf=urdf, srdf=srdf)
    raise ConfigError(
        None,
        None,
        "Baxter's model was not found (package example-robot-data)",
        f"install it with: pip install example-robot-data=={EXAMPLE_ROBOT_DATA_VERSION}",
    )


def installed_version() -> str | None:
    try:
        return metadata.version("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
