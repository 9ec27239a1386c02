"""Wheel modal basis files (YAML) → :class:`squeal_ros.model.wheel.ModalBasis`.

Format (README, "Wheel files")::

    name: my_wheel                  # optional
    description: free text          # optional
    lateral_offsets_m: [-0.02, 0.0, 0.02]   # optional: grid of u_y+ (m) for tabulated amplitudes
    modes:
      - name: 0L2                   # unique
        natural_frequency_hz: 447.0 # > 0
        damping: 1.0e-4             # structural damping factor eta (fraction), viscous xi = eta/2
        phi_y: 0.109                # mass-normalised lateral amplitude (kg^-1/2); a list with one
        phi_z: 0.0                  #   value per lateral offset when lateral_offsets_m is given

Bare names (``metro_0p85.yaml``) are looked up in the package's ``config/wheels``.
:func:`format_wheel` writes the same format (``squeal-ros wheel-modes``), with a header of
comments saying how the file was made and a comment on each mode.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import yaml

from .bag.atomic import AtomicFile
from .model.wheel import ModalBasis

__all__ = ["WheelFileError", "format_wheel", "load_wheel", "resolve_data_file", "write_wheel"]

_PACKAGE_ROOT = Path(__file__).resolve().parent


class WheelFileError(ValueError):
    """A missing or malformed wheel file (one-line message naming file, mode and field)."""


def resolve_data_file(name: str, folder: str) -> Path:
    """A file given by path, or by bare name in the package's ``config/<folder>``.

    Looks in the source tree (editable installs), the installed share folder
    (pip or colcon: ``<prefix>/share/squeal_ros/config``) and, when ROS is sourced, the
    ament index. Raises FileNotFoundError listing where it looked.
    """
    path = Path(name).expanduser()
    if path.is_file():
        return path
    if path.is_dir():
        raise FileNotFoundError(f"{name} is a directory, not a {folder[:-1]} file")
    if path.name != name:  # a path, not a bare name: nowhere else to look
        raise FileNotFoundError(f"{name}: no such file")
    candidates = [_PACKAGE_ROOT.parent / "config" / folder / name]  # source tree
    if _PACKAGE_ROOT.parent.name in (
        "site-packages",
        "dist-packages",
    ):  # <prefix>/lib/pythonX.Y/site-packages/squeal_ros -> <prefix>/share (pip, colcon)
        candidates.append(
            _PACKAGE_ROOT.parents[3] / "share" / "squeal_ros" / "config" / folder / name
        )
    try:  # only present where ROS 2 is installed
        from ament_index_python.packages import get_package_share_directory

        candidates.append(
            Path(get_package_share_directory("squeal_ros")) / "config" / folder / name
        )
    except Exception:  # noqa: BLE001 - no ament index, or the package is not in it
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"{name}: no such file (also looked in {', '.join(str(c.parent) for c in candidates)})"
    )


def _number(where, mode, field, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise WheelFileError(f"{where}: mode {mode}: {field} = {value!r} must be a finite number")
    if positive and value <= 0:
        raise WheelFileError(f"{where}: mode {mode}: {field} = {value!r} must be positive")
    return float(value)


def _amplitudes(where, mode, field, value, rows):
    if rows is None:
        return [_number(where, mode, field, value)]
    if not isinstance(value, list) or len(value) != rows:
        raise WheelFileError(
            f"{where}: mode {mode}: {field} must be a list of {rows} values,"
            " one per lateral offset"
        )
    return [_number(where, mode, field, v) for v in value]


def load_wheel(name: str) -> ModalBasis:
    """Read and validate a wheel file; WheelFileError (or FileNotFoundError) when it is not
    usable."""
    path = resolve_data_file(name, "wheels")
    where = str(path)
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        raise WheelFileError(
            f"{where}: not valid YAML" + (f" at line {mark.line + 1}" if mark else "")
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise WheelFileError(f"{where}: cannot be read ({error})") from None
    if (
        not isinstance(document, dict)
        or not isinstance(document.get("modes"), list)
        or not document["modes"]
    ):
        raise WheelFileError(f"{where}: needs a non-empty 'modes' list")
    offsets = document.get("lateral_offsets_m")
    rows = None
    if offsets is not None:
        if not isinstance(offsets, list) or not offsets:
            raise WheelFileError(
                f"{where}: lateral_offsets_m must be a non-empty list of offsets in m"
            )
        offsets = [_number(where, "-", "lateral_offsets_m", v) for v in offsets]
        if any(b <= a for a, b in zip(offsets, offsets[1:])):
            raise WheelFileError(f"{where}: lateral_offsets_m must be strictly ascending")
        rows = len(offsets)
    names, frequencies, damping, phi_y, phi_z = [], [], [], [], []
    for number, mode in enumerate(document["modes"], start=1):
        if not isinstance(mode, dict):
            raise WheelFileError(f"{where}: mode #{number} must be a mapping")
        label = str(mode.get("name", f"#{number}"))
        if not (label.strip() and label.isprintable()):
            raise WheelFileError(
                f"{where}: mode #{number}: name {label!r} must be non-empty printable text"
            )
        missing = [
            k for k in ("name", "natural_frequency_hz", "damping", "phi_y") if k not in mode
        ]
        if missing:
            raise WheelFileError(f"{where}: mode {label}: missing {', '.join(missing)}")
        unknown = sorted(set(mode) - {"name", "natural_frequency_hz", "damping", "phi_y", "phi_z"})
        if unknown:
            raise WheelFileError(f"{where}: mode {label}: unknown field {unknown[0]!r}")
        if label in names:
            raise WheelFileError(f"{where}: mode {label}: name used twice")
        names.append(label)
        frequencies.append(
            _number(
                where, label, "natural_frequency_hz", mode["natural_frequency_hz"], positive=True
            )
        )
        eta = _number(where, label, "damping", mode["damping"])
        if not 0 <= eta < 2:
            raise WheelFileError(
                f"{where}: mode {label}: damping = {eta!r} must be within [0, 2)"
                " (a fraction, not %)"
            )
        damping.append(eta)
        phi_y.append(_amplitudes(where, label, "phi_y", mode["phi_y"], rows))
        phi_z.append(
            _amplitudes(
                where,
                label,
                "phi_z",
                mode.get("phi_z", 0.0 if rows is None else [0.0] * rows),
                rows,
            )
        )
    return ModalBasis(
        names=tuple(names),
        natural_frequency_hz=frequencies,
        damping=damping,
        offsets_m=offsets if offsets is not None else [0.0],
        phi_y=list(map(list, zip(*phi_y))),
        phi_z=list(map(list, zip(*phi_z))),
    )


def _yaml_number(value: float, digits: int) -> str:
    """A float as YAML 1.1 reads it back as a float (PyYAML needs a dot in the mantissa:
    1.0e-04)."""
    text = f"{float(value):.{digits}g}"
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (f"e{exponent}" if exponent else "")


def format_wheel(
    name: str, description: str, modes, lateral_offsets_m=None, header: str = "", digits: int = 6
) -> str:
    """A wheel file's text. ``modes``: mappings with name, natural_frequency_hz, damping, phi_y,
    phi_z (one value, or one per lateral offset when ``lateral_offsets_m`` is given) and an
    optional ``comment``; ``header``: lines written as comments at the top. Numbers keep
    ``digits`` significant digits."""

    def amplitudes(value):
        if lateral_offsets_m is None:
            return _yaml_number(value, digits)
        return "[" + ", ".join(_yaml_number(v, digits) for v in value) + "]"

    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [f"name: {json.dumps(name)}", f"description: {json.dumps(description)}"]
    if lateral_offsets_m is not None:
        lines.append(
            "lateral_offsets_m: ["
            + ", ".join(_yaml_number(v, digits) for v in lateral_offsets_m)
            + "]"
        )
    lines.append("modes:")
    for mode in modes:
        fields = (
            f"name: {json.dumps(str(mode['name']))}, "
            f"natural_frequency_hz: {_yaml_number(mode['natural_frequency_hz'], digits)}, "
            f"damping: {_yaml_number(mode['damping'], digits)}, "
            f"phi_y: {amplitudes(mode['phi_y'])}, phi_z: {amplitudes(mode['phi_z'])}"
        )
        comment = f"  # {mode['comment']}" if mode.get("comment") else ""
        lines.append(f"  - {{{fields}}}{comment}")
    return "\n".join(lines) + "\n"


def write_wheel(path, text: str) -> None:
    """Write a wheel file whole or not at all (OutputError naming it when it cannot be written)."""
    with AtomicFile(path, "wheel file") as output:
        output.write(text)
