"""FMU slave: the sinusoidal drive of Eq. 21, ``V = V0 + Va sin(2 pi f (t - t_start))``."""

from conedea_fmu_common import DriverSlave


class ConeDEADriverSine(DriverSlave):
    """Cone DEA driver: sine (Eq. 21)."""

    waveform = "sine, V = V0 + Va sin(2 pi f (t - t_start)) (Eq. 21)"

    def add_parameters(self):
        self.parameter("f", 400.0, "frequency (> 0)", "Hz")

    def check(self):
        self.drives.check_drive(self.V0, self.Va, f=self.f)

    def voltage(self, t):
        return self.drives.sine(t, self.V0, self.Va, self.f, self.t_start)
