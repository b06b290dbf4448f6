"""The one driver slave: a voltage source whose waveform is a drive of the core's registry
(``conedea_plant.drives``), parameterised by the drive's name.

The FMU of a drive is a thin script generated at build time (``conedea.cosim.fmu_build``), one per
drive with a unique module name (two FMUs whose scripts share a module name clash in one process)::

    from conedea_driver_fmu import DriverSlave

    class ConeDEADriverSine(DriverSlave):
        drive_name = "sine"

Variables: the drive's settings as parameters (by their FMU symbols: ``V0``, ``Va``, ``t_start``,
then the drive's own, e.g. ``f``), and the output ``V`` [V]. The settings are checked at the end of
initialisation by the drive itself (one set of bounds and messages); a bad one is logged and every
later step is discarded.

Stepping: ``V(t + h)`` depends on the time alone, so it is computed a block ahead
(:mod:`conedea_plant.ahead`): a step that the block does not hold fills it with the communication
points the master is expected to pass next and the drive's vectorised ``voltages`` there; a step
that it holds is served from it, by conedea's FMI front without Python (the compiled step
``ahead.serve_step``) or by the Python step through the same compiled :func:`~conedea_plant.ahead.serve`:
the fast and the per-variable paths give the same doubles.
"""

import numpy as np

from conedea_fmu_common import ArraySlot, ConedeaSlave, Fmi2Causality, Fmi2Variability, Integer, String, submodule

class DriverSlave(ConedeaSlave):
    """A voltage driver: parameters from the drive's settings, output ``V``."""

    drive_name = ""
    V = ArraySlot("_v", 0)  # the output, the slot of self._v (see ConedeaSlave's fast get/set paths)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.drives = submodule(self.core, "drives")
        self.drive_class = self.drives.drive_class(self.drive_name, "fmu")
        self.description = f"Cone DEA loudspeaker driver: {self.drive_class.title}"
        for setting in self.drive_class.all_settings():
            self._declare(setting)
        self._v = np.zeros(1)
        self.real_output("V", lambda: self.V, "driving voltage [V]", slot=("_v", 0))
        self._drive = None
        # the block ahead (conedea_plant.ahead), then the output and clock
        self._ahead = submodule(self.core, "ahead")
        self._block = (*self._ahead.new_block(), self._v, self._clock)  # times, steps, values, control, counters
        self._block_table = submodule(self.core, "native").PointerTable(self._block)

    def _declare(self, setting) -> None:
        name = setting.symbol
        if setting.bound == "mapping":
            kind, convert = Integer, int
        elif setting.bound == "file":
            kind, convert = String, str
        else:
            self.parameter(name, float(setting.default), setting.fmu_description(), setting.unit or None)
            self.limits(name, minimum=0.0 if setting.bound in ("> 0", ">= 0") else
                        (None if setting.limit is None else -setting.limit), maximum=setting.limit,
                        nominal=abs(float(setting.default)) or None)
            return
        setattr(self, name, setting.default)
        self.register_variable(kind(
            name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description=setting.fmu_description(),
            getter=lambda: getattr(self, name), setter=lambda v: self._assign(name, convert(v))))
        if setting.bound == "mapping":
            by_code = {code: key for key, code in self.drives.MAPPING_NAMES.items()}
            self.enumeration(name, "SignalMapping", [(by_code[code], code, text)
                                                     for code, text in sorted(self.drives.MAPPINGS.items())])

    def _settings(self) -> dict:
        return {s.symbol: getattr(self, s.symbol) for s in self.drive_class.all_settings()}

    def compute_initial_outputs(self):
        self._drive = self.drive_class(**self._settings())  # the drive's checks raise its DriveError
        self.V = self._drive.voltage(self._t0)
        self._ahead.invalidate(self._block[4])

    def arm_fast_step(self):
        """The compiled step serves the block while the drive is good (its arrays never move)."""
        if self.failed is None and self._drive is not None:
            self.fast_step(self._ahead.serve_step, self._block_table)
        else:
            self.fast_step()

    def initial_dependencies(self, name):
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.parameter]

    def step(self, current_time, step_size):
        ahead = self._ahead
        if ahead.serve(current_time, step_size, *self._block) != ahead.TAKEN:
            ahead.fill(self._block, self._t0, current_time, step_size, self._drive.voltages)
            if ahead.serve(current_time, step_size, *self._block) != ahead.TAKEN:
                return self.error(f"{self.instance_name}: the step ({current_time!r}, {step_size!r}) s "
                                  "is not the first of the block just filled; step discarded")
        return True

    def save_state(self):
        return {"values": self._settings(), "V": self.V, "drive": self._drive}

    def restore_state(self, state):
        for name, value in state["values"].items():
            setattr(self, name, value)
        self.V, self._drive = state["V"], state["drive"]
        self._ahead.invalidate(self._block[4])  # filled again at the next step
