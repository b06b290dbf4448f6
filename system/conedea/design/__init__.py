"""Designer tools on the plant model: sensitivities (:mod:`.sensitivity`), fitting to a measured
curve (:mod:`.fit`, readers in :mod:`.measurement`), design optimisation (:mod:`.optimise`) and
Monte Carlo studies over manufacturing tolerances (:mod:`.study`). Every tool evaluates the same
quantities (:mod:`.quantities`)."""
