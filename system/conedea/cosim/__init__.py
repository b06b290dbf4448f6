"""Co-simulation: the generic FMI 2.0 master, SSP files, building the FMUs, the speaker as a system of FMUs."""
