"""An overlay of robot.toml keys (``identified.toml``): written by `rss6 identify`, taken by
`rss6 run --nominal FILE` as the controller's nominal model, key by key, as controller
FMU parameters (``controller.<key>[i]``, the way the sweeps set controller parameters)."""
from __future__ import annotations

from pathlib import Path


def write_overlay(path: Path, keys: dict, header: str) -> Path:
    """identified.toml: the robot.toml keys, grouped by table."""
    tables: dict[str, list[str]] = {}
    for key, value in keys.items():
        table, _, leaf = key.rpartition(".")
        text = (f"[{', '.join(f'{v:.9g}' for v in value)}]" if isinstance(value, list)
                else f"{value:.9g}")
        tables.setdefault(table, []).append(f"{leaf} = {text}")
    blocks = [f"[{table}]\n" + "\n".join(lines) for table, lines in tables.items()]
    path.write_text(header + "\n\n" + "\n\n".join(blocks) + "\n")
    return path


def overlay_sets(path: Path) -> dict[str, str]:
    """An overlay's keys as the controller FMU's parameter sets (``controller.<key>[i]``),
    the way the sweeps set controller parameters."""
    import tomllib

    def flatten(tree, prefix=""):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flatten(value, f"{prefix}{key}.")
            else:
                yield f"{prefix}{key}", value

    sets = {}
    for key, value in flatten(tomllib.loads(path.read_text())):
        if isinstance(value, list):
            sets.update({f"controller.{key}[{i + 1}]": repr(float(v)) for i, v in enumerate(value)})
        else:
            sets[f"controller.{key}"] = repr(float(value))
    return sets
