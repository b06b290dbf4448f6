"""conedea: system-level tools (analysis, co-simulation master, scenes, command line)."""
