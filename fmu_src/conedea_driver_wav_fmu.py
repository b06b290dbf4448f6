"""FMU slave: an audio file (WAV, any common sample rate, channels averaged) mapped onto the voltage
like Eq. 21 or Eq. 22 (parameter ``mapping``), resampled to the master's time by linear interpolation."""

from conedea_fmu_common import DriverSlave, Fmi2Causality, Fmi2Variability, String, mapping_parameter


class ConeDEADriverWav(DriverSlave):
    """Cone DEA driver: audio file."""

    waveform = "audio file (WAV) s(t) in [-1, 1], sine (Eq. 21) or square-rooted (Eq. 22) mapping"

    def add_parameters(self):
        self.file = ""
        self.register_variable(String(
            "file", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description="path of the WAV file",
            getter=lambda: self.file, setter=lambda v: setattr(self, "file", str(v))))
        mapping_parameter(self)
        self._signal = None

    def check(self):
        self.drives.check_drive(self.V0, self.Va, self.mapping)

    def prepare(self):
        self._signal = self.drives.read_wav(self.file)

    def voltage(self, t):
        return self.drives.audio(t, self._signal, self.V0, self.Va, self.t_start, self.mapping)
