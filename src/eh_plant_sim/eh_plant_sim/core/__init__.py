"""Pure plant core (no rclpy): parameters, friction and load, simulation plant and design model."""

from eh_plant_sim.core.parameters import (
    STATE_NAMES,
    DisturbanceParameters,
    EndStops,
    PlantParameters,
    SimulationConfig,
    default_config_path,
    load_simulation_config,
)
from eh_plant_sim.core.plant import (
    DesignModelPlant,
    SimulationPlant,
    disturbance_force,
    external_load,
    friction_force,
)

__all__ = [
    "STATE_NAMES",
    "DesignModelPlant",
    "DisturbanceParameters",
    "EndStops",
    "PlantParameters",
    "SimulationConfig",
    "SimulationPlant",
    "default_config_path",
    "disturbance_force",
    "external_load",
    "friction_force",
    "load_simulation_config",
]
