"""Simulator of cpt: Farrell filament plume, stochastic flow field, vehicle, sensors, camera."""

__version__ = "0.1.0"
