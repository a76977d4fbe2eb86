"""omniadapt: modelling, simulation and singularity-free adaptive control of uncertain omnidirectional robots.

Implements Huang & Hung, "Singularity-Free Adaptive Control for Uncertain Omnidirectional Mobile Robots",
with the corrections of ``shared/paper/ERRATA.md``.
"""

from .model import Geometry, Physics, Robot, paper_robot

__version__ = "0.1.0"

__all__ = ["Geometry", "Physics", "Robot", "__version__", "paper_robot"]
