"""Sources of small FMUs that the master tests build: the master must run FMUs it did not make."""

SOURCE = '''
import math
from pythonfmu import Fmi2Slave, Real, Fmi2Causality, Fmi2Variability, Fmi2Initial


class {name}(Fmi2Slave):
    description = "y(t) = a sin(2 pi f t), evaluated at the end of each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 1.0
        self.f = 1.0
        self.y = 0.0
        self.register_variable(Real("a", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("f", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, t, dt):
        self.y = self.a * math.sin(2 * math.pi * self.f * (t + dt))
        return True
'''

INTEGRATOR = '''
from pythonfmu import Fmi2Slave, Real, Fmi2Causality, Fmi2Variability, Fmi2Initial
from pythonfmu.enums import Fmi2Status


class {name}(Fmi2Slave):
    description = "x' = k u with u held over the step; refuses the step (do_step False) once x exceeds x_max"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.x_max = 1e300
        self.u = 0.0
        self.x = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("x_max", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, t, dt):
        self.x += self.k * self.u * dt
        if self.x > self.x_max:
            self.log(f"x = {{self.x}} exceeds x_max = {{self.x_max}} at t = {{t + dt}}", status=Fmi2Status.discard)
            return False
        return True
'''
