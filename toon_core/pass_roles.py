"""The render passes the styles read, in one table: what each is called, its width, where to enable it.

Every other module (the EXR reader and writer, the command line, the messages,
Blender's pass writer) reads this table instead of spelling pass names itself.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PassRole:
    """One pass the styles can use.

    name : the role's name in ``Passes`` and in ``--pass ROLE=NAME``.
    channels : 1 for a plane, 3 for a vector or colour.
    blender_names : the pass's names in Blender's EXRs, 5.x first, then 4.x.
    suffixes : the channel suffixes Blender writes, in order.
    where_to_enable : where a Blender user turns it on.
    required : every style needs it.
    file_output_names : the pass's names where a compositor File Output node
        writes them differently (multilayer EXR, no view layer prefix:
        ``Depth.V``, ``Alpha.V``, ``Object Index.V`` / 4.x ``IndexOB.V``);
        the other passes keep their render names there (``Normal.X``,
        ``Diffuse Color.R``, 4.x ``DiffCol.R``).
    file_output_suffixes : the channel suffixes of ``file_output_names``.
    """

    name: str
    channels: int
    blender_names: tuple[str, ...]
    suffixes: tuple[str, ...]
    where_to_enable: str
    required: bool = False
    file_output_names: tuple[str, ...] = ()
    file_output_suffixes: tuple[str, ...] = ()


PASS_ROLES: tuple[PassRole, ...] = (
    PassRole("depth", 1, ("Depth",), ("Z",), "View Layer Properties ▸ Passes ▸ Data ▸ Z", required=True,
             file_output_names=("Depth",), file_output_suffixes=("V",)),
    PassRole("normal", 3, ("Normal",), ("X", "Y", "Z"), "View Layer Properties ▸ Passes ▸ Data ▸ Normal",
             required=True),
    PassRole("albedo", 3, ("Diffuse Color", "DiffCol"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Color", required=True),
    PassRole("light_direct", 3, ("Diffuse Direct", "DiffDir"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Direct"),
    PassRole("light_indirect", 3, ("Diffuse Indirect", "DiffInd"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Indirect"),
    PassRole("alpha", 1, ("Combined",), ("A",), "Render Properties ▸ Film ▸ Transparent",
             file_output_names=("Alpha",), file_output_suffixes=("V",)),
    PassRole("object_index", 1, ("Object Index", "IndexOB"), ("X",),
             "View Layer Properties ▸ Passes ▸ Data ▸ Object Index (Cycles)",
             file_output_names=("Object Index", "IndexOB"), file_output_suffixes=("V",)),
    PassRole("emission", 3, ("Emission", "Emit"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Emission"),
)

ROLES_BY_NAME: dict[str, PassRole] = {role.name: role for role in PASS_ROLES}

REQUIRED_ROLES: tuple[str, ...] = tuple(role.name for role in PASS_ROLES if role.required)

LIGHT_PARTS = ("light_direct", "light_indirect")
"""The passes that add up to the ``light`` role."""

PASSES_ROLES: dict[str, int] = {
    **{role.name: role.channels for role in PASS_ROLES if role.name not in LIGHT_PARTS},
    "light": 3,
}
"""The roles a ``Passes`` holds (light is direct + indirect) and their channel counts."""

WHERE_TO_ENABLE: dict[str, str] = {
    **{role.name: role.where_to_enable for role in PASS_ROLES},
    "light": "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Direct and Indirect",
}
