"""Read-only observers: recorder, ride metrics (EF), breakdown events, interface energy, mapping signs."""
from cosim.observers.base import Observer
from cosim.observers.breakdown import Breakdowns
from cosim.observers.energy import InterfaceEnergy
from cosim.observers.port_sign import PortSignCheck
from cosim.observers.recorder import MemoryRecorder, Recorder, read_recording
from cosim.observers.ride import RideMetrics, crest_factor

__all__ = [
    "Breakdowns",
    "InterfaceEnergy",
    "MemoryRecorder",
    "Observer",
    "PortSignCheck",
    "Recorder",
    "RideMetrics",
    "crest_factor",
    "read_recording",
]
