"""What ``pip install`` leaves behind, without network or a build: package sources plus a dist-info."""

from pathlib import Path


def write_dist_info(target: Path, name: str, version: str, entry_points: dict[str, dict[str, str]]) -> None:
    """``<name>-<version>.dist-info`` with METADATA and ``entry_points.txt`` in ``target`` (on sys.path)."""
    info = target / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    groups = [f"[{group}]\n" + "".join(f"{key} = {value}\n" for key, value in points.items())
              for group, points in entry_points.items()]
    (info / "entry_points.txt").write_text("\n".join(groups))
