"""Wheel modal bases from a cross-section by axisymmetric finite elements (the ``fem`` extra).

No ROS and no file I/O: :mod:`.profile` validates the section polygon, :mod:`.mesh` meshes it
with gmsh, :mod:`.axisymmetric` assembles and solves each Fourier harmonic with scikit-fem,
:mod:`.modes` names the modes and reads them at the contact point.
"""

from .axisymmetric import STEEL, Material
from .modes import WheelMode, WheelModes, compute_wheel_modes, paper_damping
from .profile import Profile, ProfileError

__all__ = [
    "Material",
    "STEEL",
    "Profile",
    "ProfileError",
    "WheelMode",
    "WheelModes",
    "compute_wheel_modes",
    "paper_damping",
]
