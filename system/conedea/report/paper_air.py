"""The paper's report beyond the paper: the modes and the SPL with and without air loading (issue 15).

The paper (Sect. 5) leaves the air out and names what it would do: the acoustic added mass of mode 02
"can be as high as 50-60 % of the DE membrane mass, ... reductions of at least 20 % in the natural
frequency". With :mod:`conedea_plant.air_loading` both are measured here: mode 2 (the first
transverse membrane mode, the paper's 02) in vacuo and in air (``K phi = w^2 (M + M_a(w)) phi``), its
modal added mass ``phi^T M_a(w) phi`` against the membrane's ``phi^T M_membrane phi`` (the plant's mass
without the disc's ``M_e``), and the SPL at 1 m in both cases.
"""

from __future__ import annotations

import numpy as np

from conedea.report import plots_linear


def air_loading(ctx):
    """The ``air`` entry of the report (a figure of :mod:`conedea.report.paper`)."""
    from conedea.analysis.linear import LinearPlant
    from conedea.report.paper import BIAS, Figure, Statement, _save, _write_csv, _write_json

    fig = Figure("air", "Beyond the paper: air loading (the radiation impedance on the membrane and disc)")
    model = ctx.model
    f = np.geomspace(20.0, 3000.0, 300 if ctx.quick else 1000)
    vacuo = LinearPlant.at_bias(model, BIAS)
    air = LinearPlant.at_bias(model, BIAS, air_loading=True)
    md0, md1 = vacuo.undamped_modes, air.undamped_modes
    s0, s1 = vacuo.spl_curve(f, 200.0).spl_db, air.spl_curve(f, 200.0).spl_db
    _save(plots_linear.spl_family, ctx.out / "air_spl.png", f, {"in vacuo (the paper)": s0, "with air loading": s1},
          f"SPL at {ctx.params.h_r:g} m, V0 = {BIAS:g} V, Va = 200 V, n = {ctx.params.n}")
    _write_csv(ctx.out / "air_spl.csv", ["frequency_hz", "spl_vacuo_db", "spl_air_db"], [f, s0, s1])
    count = min(md0.frequencies_hz.size, md1.frequencies_hz.size, 8)
    _write_json(ctx.out / "air_modes.json", {"frequencies_vacuo_hz": md0.frequencies_hz[:count],
                                             "frequencies_air_hz": md1.frequencies_hz[:count],
                                             "kinds_vacuo": md0.kinds[:count], "kinds_air": md1.kinds[:count]})
    fig.files = ["air_spl.png", "air_spl.csv", "air_modes.json"]
    drop = 1.0 - md1.frequencies_hz[1] / md0.frequencies_hz[1]
    phi = md1.shapes[:, 1]
    Ma, _ = air.air.mass_and_resistance([md1.angular_frequencies[1]])
    M_membrane = air.lin.mass.toarray()
    M_membrane[model.disc, model.disc] -= model.params.M_e
    ratio = float(phi @ Ma[0] @ phi / (phi @ M_membrane @ phi))
    changes = ", ".join(f"{a:.0f} -> {b:.0f}" for a, b in zip(md0.frequencies_hz[:count], md1.frequencies_hz[:count]))
    fig.statements = [
        Statement("The acoustic added mass of mode 02 can be as high as 50-60 % of the DE membrane mass.",
                  f"mode 2 ({md1.kinds[1]}): modal added mass {100 * ratio:.0f} % of the membrane's modal mass "
                  f"at its frequency in air", None),
        Statement("Air loading reduces the natural frequency (of mode 02) by at least 20 %.",
                  f"mode 2: {md0.frequencies_hz[1]:.1f} Hz in vacuo, {md1.frequencies_hz[1]:.1f} Hz in air "
                  f"({100 * drop:.1f} % lower); modes 1-{count} [Hz]: {changes}", bool(drop >= 0.20)),
        Statement("(not in the paper) The SPL with air loading.",
                  f"largest change {np.max(np.abs(s1 - s0)):.1f} dB over 20 Hz - 3 kHz (mean {np.mean(s1 - s0):+.1f} dB)",
                  None),
    ]
    fig.settings = {"elements": ctx.params.n, "bias_V": BIAS, "amplitude_V": 200.0, "frequencies": f.size,
                    "air": "front face (membrane and disc), Rayleigh kernel with the baffle's image"}
    return fig
