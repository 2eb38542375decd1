"""Scenario + Actions -> flat arrays for the kernels (net topology, masses, threads, bodies)."""

from .net import NetTopology, build_topology
from .system import SystemModel, SystemState, build_model

__all__ = ["NetTopology", "build_topology", "SystemModel", "SystemState", "build_model"]
