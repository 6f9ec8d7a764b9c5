"""Physical models: atmosphere, aerodynamics, propulsion, heating, equations of motion."""

from .aerodynamics import NewtonianForebody
from .atmosphere import ExponentialAtmosphere
from .backend import is_symbolic, ops
from .eom import STATE_NAMES, STATE_UNITS, EnergyStateEOM, FlightState
from .heating import StagnationHeating
from .propulsion import Scramjet
from .vehicle import Planet, Vehicle

__all__ = [
    "EnergyStateEOM", "ExponentialAtmosphere", "FlightState", "NewtonianForebody", "Planet",
    "STATE_NAMES", "STATE_UNITS", "Scramjet", "StagnationHeating", "Vehicle", "is_symbolic", "ops",
]
