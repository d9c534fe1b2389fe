"""fe: meshes -> elements -> sparse components."""

from .component import (
    DOF_NAMES,
    Component,
    ComponentBuilder,
    Connection,
    ModelError,
    dof_digits,
    dof_index,
    finite_number,
    is_file,
)
from .elements.lumped import add_mass, add_spring, rigid_component
from .io import build_component, read_component

__all__ = [
    "DOF_NAMES", "Component", "ComponentBuilder", "Connection", "ModelError", "dof_digits",
    "dof_index", "finite_number", "is_file", "add_mass", "add_spring", "rigid_component", "build_component",
    "read_component",
]
