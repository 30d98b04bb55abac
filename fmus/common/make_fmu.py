"""Zip a C FMU: ``modelDescription.xml`` + ``binaries/linux64/<name>.so`` (+ resources).

Usage (from the repository root, as the build.mk fragments call it)::

    python fmus/common/make_fmu.py --model-description fmus/trivial/modelDescription.xml \
        --binary fmus/build/Trivial/binaries/linux64/Trivial.so \
        [--resources DIR] [--extra-binary LIB ...] --out fmus/build/Trivial.fmu

``--extra-binary`` adds a library the FMU's shared object loads (found beside it through
its ``$ORIGIN`` run path), e.g. the MuJoCo plant's libmujoco.

``--platform x86_64-linux`` puts the binary where FMI 3.0 wants it. The shared object must
be named after the ``modelIdentifier`` of the ``<CoSimulation>`` element; the script checks that and exits with a message otherwise.
Only the standard library is used, so the build does not depend on fmpy.
"""
from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ElementTree
import zipfile
from pathlib import Path

# Fixed entry timestamp: the same inputs give the same archive bytes.
ZIP_DATE = (2020, 1, 1, 0, 0, 0)


class FmuPackagingError(RuntimeError):
    """The inputs do not make a consistent FMU; the message names the file."""


def model_identifier(model_description: Path) -> str:
    """The ``modelIdentifier`` of the ``<CoSimulation>`` element."""
    root = ElementTree.parse(model_description).getroot()
    cosim = root.find("CoSimulation")
    if cosim is None or not cosim.get("modelIdentifier"):
        raise FmuPackagingError(f"{model_description}: no <CoSimulation modelIdentifier=...>")
    return cosim.get("modelIdentifier")


def _add(archive: zipfile.ZipFile, source: Path, name: str) -> None:
    entry = zipfile.ZipInfo(name, date_time=ZIP_DATE)
    entry.compress_type = zipfile.ZIP_DEFLATED
    entry.external_attr = 0o644 << 16
    archive.writestr(entry, source.read_bytes())


def package_fmu(model_description: Path, binary: Path, out: Path,
                resources: Path | None = None, platform: str = "linux64",
                extra_binaries: list[Path] = ()) -> Path:
    """Write the FMU archive ``out`` and return its path."""
    identifier = model_identifier(model_description)
    if binary.name != f"{identifier}.so":
        raise FmuPackagingError(
            f"{binary}: must be named {identifier}.so after the modelIdentifier")
    if not binary.is_file():
        raise FmuPackagingError(f"{binary}: shared object not found")
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_suffix(".fmu.partial")
    with zipfile.ZipFile(partial, "w") as archive:
        _add(archive, model_description, "modelDescription.xml")
        _add(archive, binary, f"binaries/{platform}/{binary.name}")
        for library in extra_binaries:
            if not library.is_file():
                raise FmuPackagingError(f"{library}: library not found")
            _add(archive, library, f"binaries/{platform}/{library.name}")
        if resources is not None:
            for path in sorted(p for p in resources.rglob("*") if p.is_file()):
                _add(archive, path, f"resources/{path.relative_to(resources).as_posix()}")
    partial.replace(out)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model-description", type=Path, required=True)
    parser.add_argument("--binary", type=Path, required=True)
    parser.add_argument("--resources", type=Path)
    parser.add_argument("--extra-binary", type=Path, action="append", default=[])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--platform", default="linux64",
                        help="binaries/ folder: linux64 (FMI 2.0) or x86_64-linux (FMI 3.0)")
    args = parser.parse_args(argv)
    try:
        package_fmu(args.model_description, args.binary, args.out, args.resources,
                    args.platform, args.extra_binary)
    except FmuPackagingError as error:
        print(f"make_fmu: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
