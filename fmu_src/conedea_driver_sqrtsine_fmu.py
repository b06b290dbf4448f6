"""FMU slave: the square-rooted sinusoidal drive of Eq. 22,
``V = sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start)))``."""

from conedea_fmu_common import DriverSlave


class ConeDEADriverSqrtSine(DriverSlave):
    """Cone DEA driver: square-rooted sine (Eq. 22)."""

    waveform = "square-rooted sine, V = sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start))) (Eq. 22)"

    def add_parameters(self):
        self.parameter("f", 400.0, "frequency (> 0)", "Hz")

    def check(self):
        self.drives.check_drive(self.V0, self.Va, self.drives.SQUARE_ROOTED, f=self.f)

    def voltage(self, t):
        return self.drives.square_rooted_sine(t, self.V0, self.Va, self.f, self.t_start)
