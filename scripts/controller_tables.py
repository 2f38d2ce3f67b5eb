"""Generate ``hha_ctrl/c/hha_controller_tables.c``, the data of the C control law, from the
Python it mirrors: the controller FMU's parameter table and start values
(``fmu/controller_slave.py``'s ``VARIABLES``), the default ``ArmParams`` of the nominal
arm model, the fuzzy readings of Fig. 5(c) (``hha_ctrl.fuzzy.READINGS``), the paper's
input universes and rule table.

    python scripts/controller_tables.py          # rewrite the file
    python scripts/controller_tables.py --check  # exit 1 if the committed file differs

``tests/test_ctrl_law_c.py`` regenerates it and compares.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "hha_ctrl" / "c" / "hha_controller_tables.c"

#: ArmParams._build_coefficients' mass terms: mass_scale times these factors, left to right
#: (``k * rho4 * 2 * l1`` is ``((k * rho4) * 2) * l1``); a callable gets the params.
MASS_FACTORS = {
    "m_s1": ("rho4", 2.0, "l1"),
    "m_s2": ("rho4", 2.0, "l1"),
    "m_s3": ("m9",),
    "m_ab": ("rho2", "l2"),
    "m_cb": ("rho2", "l6"),
    "m_rb": ("rho2", lambda p: math.sqrt(p.l6**2 - p.l3**2)),
    "m_cd": ("rho3", "l5"),
    "m_g": ("motor3_mass",),
    "i_g": ("motor3_inertia",),
    "m_de": ("rho_wrist", "l10"),
    "m_ef": ("rho_wrist", "l11"),
    "m_di": ("rho_wrist", "l15"),
}


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _num(x: float) -> str:
    return repr(float(x))


def _param_table() -> list[str]:
    from fmu.controller_slave import POSITIVE_PARAMETERS, VARIABLES

    lines = ["const hha_ctrl_param hha_ctrl_params[] = {"]
    count = 0
    for var in VARIABLES:
        if var.kind != "fixed":
            continue
        base, joint = var.name, None
        if var.type_name == "Real" and base[-1] in "123" and base[:-1] in _VECTORS:
            base, joint = base[:-1], int(base[-1]) - 1
        field = base if joint is None else f"{base}[{joint}]"
        kind = {"Integer": "I", "Boolean": "B", "Real": "R"}[var.type_name]
        lo, hi = (var.min, var.max) if kind == "I" else (0, 0)
        low = int(kind == "R" and var.min is not None)
        positive = int(kind == "R" and var.name.startswith(POSITIVE_PARAMETERS))
        lines.append(
            f"    {{{_c_string(var.name)}, '{kind}', offsetof(hha_controller_params, {field}), "
            f"{lo}, {hi}, {low}, {positive}, {_c_string(var.unit or '')},\n"
            f"     {_c_string(var.description if kind == 'I' else '')}}},"
        )
        count += 1
    lines += ["};", f"const int hha_ctrl_n_params = {count};", ""]
    return lines


_VECTORS = ("surface_gain", "reaching_gain", "switching_gain_smc", "switching_gain_smc_eso",
            "eso_bandwidth", "nominal_mass", "nominal_damping", "nominal_load")  # fmt: skip


def _defaults() -> list[str]:
    from fmu.controller_slave import VARIABLES

    starts = {v.name: v.start for v in VARIABLES if v.kind == "fixed"}
    lines = ["const hha_controller_params hha_ctrl_defaults = {"]
    for name, value in starts.items():
        if name[-1] in "123" and name[:-1] in _VECTORS:
            if name[-1] != "1":
                continue
            vector = ", ".join(_num(starts[f"{name[:-1]}{j}"]) for j in (1, 2, 3))
            lines.append(f"    .{name[:-1]} = {{{vector}}},")
        elif isinstance(value, bool):
            lines.append(f"    .{name} = {int(value)},")
        elif isinstance(value, int):
            lines.append(f"    .{name} = {value},")
        else:
            lines.append(f"    .{name} = {_num(value)},")
    lines += ["    .fuzzy_scale = 1.0,", "};", ""]
    return lines


def _arm() -> list[str]:
    from hha_plant import ArmParams, params

    p = ArmParams()
    base = p.coefficients
    lines = [
        "/* ArmParams._build_coefficients: the default geometry, the structural masses times",
        " * mass_scale in Python's order of operations, the payload. */",
        "void hha_ctrl_arm_coefficients(double mass_scale, double payload_mass, double *c) {",
    ]
    for index, name in enumerate(params.gen.COEFF_NAMES):
        if name == "m_pay":
            value = "payload_mass"
        elif name in MASS_FACTORS:
            factors = (
                f if isinstance(f, float) else (f(p) if callable(f) else getattr(p, f))
                for f in MASS_FACTORS[name]
            )
            value = " * ".join(["mass_scale", *(_num(f) for f in factors)])
        else:
            value = _num(base[index])
        lines.append(f"    c[{index}] = {value}; /* {name} */")
    lo = ", ".join(_num(r[0]) for r in p.stroke_ranges)
    hi = ", ".join(_num(r[1]) for r in p.stroke_ranges)
    lines += [
        "}", "",
        f"const double hha_ctrl_arm_lo[3] = {{{lo}}}, hha_ctrl_arm_hi[3] = {{{hi}}};",
        f"const double hha_ctrl_arm_gain = {_num(p.disturbance_gain)};", "",
    ]  # fmt: skip
    return lines


def _fuzzy() -> list[str]:
    from hha_ctrl import fuzzy

    readings = list(fuzzy.READINGS.values())
    assert [r.name for r in readings] == ["tens", "literal", "split-m2", "split-m50"]
    assert fuzzy.SHAPES == ("neighbour", "equal")
    peaks = ",\n    ".join("{" + ", ".join(map(_num, r.peaks)) + "}" for r in readings)
    universe = ", ".join(f"{{{_num(r.universe[0])}, {_num(r.universe[1])}}}" for r in readings)
    e, r = fuzzy.paper_error_input(), fuzzy.paper_rate_input()
    assert len(e.sets) == len(r.sets) == 7
    index = {label: k for k, label in enumerate(fuzzy.OUTPUT_LABELS)}
    rules = ",\n    ".join(
        "{" + ", ".join(str(index[label]) for label in row) + "}" for row in fuzzy.PAPER_RULE_TABLE
    )
    return [
        f"/* READINGS {', '.join(x.name for x in readings)}: peaks VVS..VVB, m/s^2 */",
        f"const double hha_ctrl_reading_peaks[HHA_CTRL_N_READINGS][HHA_CTRL_N_OUT] = {{\n    "
        f"{peaks}}};",
        f"const double hha_ctrl_reading_universe[HHA_CTRL_N_READINGS][2] = {{{universe}}};", "",
        f"const double hha_ctrl_error_universe[2] = {{{_num(e.universe[0])}, "
        f"{_num(e.universe[1])}}};",
        f"const double hha_ctrl_rate_universe[2] = {{{_num(r.universe[0])}, "
        f"{_num(r.universe[1])}}};",
        f"/* PAPER_RULE_TABLE as indices into {', '.join(fuzzy.OUTPUT_LABELS)} */",
        f"const int hha_ctrl_rules[HHA_CTRL_N_IN][HHA_CTRL_N_IN] = {{\n    {rules}}};",
    ]  # fmt: skip


def generated() -> str:
    """The text of :data:`TARGET`."""
    head = [
        "/* Generated by scripts/controller_tables.py from fmu/controller_slave.py, "
        "hha_plant.ArmParams",
        " * and hha_ctrl.fuzzy. Do not edit. */",
        "#include <stddef.h>", "", '#include "hha_controller_tables.h"', "",
    ]  # fmt: skip
    return "\n".join([*head, *_param_table(), *_defaults(), *_arm(), *_fuzzy()]) + "\n"


def main(argv: list[str]) -> int:
    text = generated()
    if "--check" in argv:
        same = TARGET.read_text(encoding="utf-8") == text
        print(f"{TARGET.name}: {'up to date' if same else 'differs: regenerate it'}")
        return 0 if same else 1
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main(sys.argv[1:]))
