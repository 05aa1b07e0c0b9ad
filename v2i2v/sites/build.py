"""Build a site's SUMO net from its plain-XML sources with the pinned netconvert.

Each site folder holds ``<site>.nod.xml``, ``<site>.edg.xml`` (and, where
needed, ``<site>.con.xml`` / ``<site>.tll.xml``) and a netconvert configuration
``<site>.netccfg`` with relative paths; the built ``<site>.net.xml`` is
committed next to them. The binary is the one of the ``eclipse-sumo`` package
pinned by the project, never a system install, so a rebuild gives the committed
file again (apart from the ``generated on`` header, see
:func:`strip_generated_header`).

Rebuild every bundled site, or the named ones::

    python -m v2i2v.sites.build [site ...]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

from v2i2v.config import ConfigError
from v2i2v.sim.simulation import sumo_binary, sumo_home
from v2i2v.sites.site import NETWORKS_DIR, resolve_site_dir

_GENERATED_HEADER = re.compile(r"<!-- generated on .*?-->\s*", re.DOTALL)


class NetBuildError(RuntimeError):
    """netconvert failed on a site; the message names the site and holds netconvert's stderr."""


def netconvert_binary() -> Path:
    """The pinned netconvert executable (of the ``eclipse-sumo`` package, not a system install)."""
    return sumo_binary("netconvert")


def site_netccfg(site_dir: Path) -> Path:
    """The one ``*.netccfg`` of a site folder."""
    configs = sorted(Path(site_dir).glob("*.netccfg"))
    if len(configs) != 1:
        found = ", ".join(c.name for c in configs) or "none"
        raise ConfigError(f"{site_dir}: expected exactly one .netccfg file, found {found}")
    return configs[0]


def build_net(site_dir: Path, out: Path | None = None) -> Path:
    """Run netconvert on ``site_dir``'s .netccfg; write ``out`` (default: the committed net).

    Returns the path of the written net. Raises :class:`NetBuildError` naming
    the site, with netconvert's stderr, if netconvert fails.
    """
    site_dir = Path(site_dir).resolve()
    config = site_netccfg(site_dir)
    out = (site_dir / f"{config.stem}.net.xml") if out is None else Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    # netconvert copies its options into the net's header: keep paths inside the folder relative
    target = out.relative_to(site_dir) if out.is_relative_to(site_dir) else out
    cmd = [str(netconvert_binary()), "-c", config.name, "--output-file", str(target)]
    # SUMO_HOME points at the pinned package so XML validation uses its schemas.
    env = {**os.environ, "SUMO_HOME": str(sumo_home())}
    proc = subprocess.run(cmd, cwd=site_dir, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise NetBuildError(
            f"netconvert failed for site {site_dir.name!r} ({config}), exit code {proc.returncode}:\n"
            f"{proc.stderr.strip() or proc.stdout.strip()}"
        )
    if not out.is_file():
        raise NetBuildError(f"netconvert reported success for site {site_dir.name!r} but wrote no {out}")
    return out


def strip_generated_header(text: str) -> str:
    """``text`` of a net file without the leading ``<!-- generated on ... -->`` comment.

    That comment holds the build time and the options netconvert ran with
    (paths included), so it differs between two otherwise identical builds.
    """
    return _GENERATED_HEADER.sub("", text, count=1)


def buildable_sites() -> list[Path]:
    """Folders under ``networks/`` that hold a netconvert configuration."""
    if not NETWORKS_DIR.is_dir():
        return []
    return sorted(p for p in NETWORKS_DIR.iterdir() if p.is_dir() and any(p.glob("*.netccfg")))


def _site_dir(site: str) -> Path:
    candidate = Path(site)
    if candidate.is_dir() and any(candidate.glob("*.netccfg")):
        return candidate
    return resolve_site_dir(site)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m v2i2v.sites.build``."""
    parser = argparse.ArgumentParser(description="Rebuild the SUMO nets of bundled sites (default: all).")
    parser.add_argument("sites", nargs="*", help="site names or folders (default: every bundled site)")
    args = parser.parse_args(argv)
    for site in args.sites or buildable_sites():
        try:
            net = build_net(_site_dir(str(site)))
        except (ConfigError, NetBuildError) as exc:
            print(exc, file=sys.stderr)
            return 1
        print(f"built {net}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
