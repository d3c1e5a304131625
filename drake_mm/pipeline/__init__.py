"""Scenario to run: loading, validation, the station (Fig. 4), simulation and outputs."""
