"""FMU slave: a logarithmic sine sweep from ``f_start`` to ``f_stop`` over ``duration``, mapped onto the
voltage like Eq. 21 or Eq. 22 (parameter ``mapping``)."""

from conedea_fmu_common import DriverSlave, mapping_parameter


class ConeDEADriverSweep(DriverSlave):
    """Cone DEA driver: logarithmic sweep."""

    waveform = "logarithmic sweep f_start -> f_stop over duration, sine (Eq. 21) or square-rooted (Eq. 22) mapping"

    def add_parameters(self):
        self.parameter("f_start", 20.0, "start frequency (> 0)", "Hz")
        self.parameter("f_stop", 20000.0, "stop frequency (> 0)", "Hz")
        self.parameter("duration", 1.0, "duration of the sweep (> 0); the bias V0 alone after it", "s")
        mapping_parameter(self)

    def check(self):
        self.drives.check_drive(self.V0, self.Va, self.mapping, f_start=self.f_start,
                                f_stop=self.f_stop, duration=self.duration)

    def voltage(self, t):
        return self.drives.log_sweep(t, self.V0, self.Va, self.f_start, self.f_stop, self.duration,
                                     self.t_start, self.mapping)
