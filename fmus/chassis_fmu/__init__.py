"""The PyBullet tracked chassis exported as an FMI 2.0 co-simulation FMU (pythonfmu)."""
from fmus.chassis_fmu.build import CHASSIS_FMU_NAME, build_chassis_fmu, build_chassis_fmu_isolated

__all__ = ["build_chassis_fmu", "build_chassis_fmu_isolated", "CHASSIS_FMU_NAME"]
