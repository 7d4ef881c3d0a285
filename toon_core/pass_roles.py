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
    view_layer_property : the ``bpy.types.ViewLayer`` switch that renders it
        (Blender's pass writer turns these on).
    cycles_only : only Cycles renders it (EEVEE skips it silently).
    cryptomatte : for identity roles, the Cryptomatte type they are decoded
        from (``"object"``, ``"material"``); such roles have no ``blender_names``.
    ui_name : what Blender's interface calls it (default the first of ``blender_names``).
    """

    name: str
    channels: int
    blender_names: tuple[str, ...]
    suffixes: tuple[str, ...]
    where_to_enable: str
    required: bool = False
    file_output_names: tuple[str, ...] = ()
    file_output_suffixes: tuple[str, ...] = ()
    view_layer_property: str = ""
    cycles_only: bool = False
    cryptomatte: str = ""
    ui_name: str = ""

    @property
    def label(self) -> str:
        """The pass's name in Blender's interface: ``Diffuse Color``, ``Cryptomatte Object``."""
        return self.ui_name or self.blender_names[0]


PASS_ROLES: tuple[PassRole, ...] = (
    PassRole("depth", 1, ("Depth",), ("Z",), "View Layer Properties ▸ Passes ▸ Data ▸ Z", required=True,
             file_output_names=("Depth",), file_output_suffixes=("V",), view_layer_property="use_pass_z"),
    PassRole("normal", 3, ("Normal",), ("X", "Y", "Z"), "View Layer Properties ▸ Passes ▸ Data ▸ Normal",
             required=True, view_layer_property="use_pass_normal"),
    PassRole("albedo", 3, ("Diffuse Color", "DiffCol"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Color", required=True,
             view_layer_property="use_pass_diffuse_color"),
    PassRole("light_direct", 3, ("Diffuse Direct", "DiffDir"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Direct",
             view_layer_property="use_pass_diffuse_direct"),
    PassRole("light_indirect", 3, ("Diffuse Indirect", "DiffInd"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Indirect",
             view_layer_property="use_pass_diffuse_indirect", cycles_only=True),
    PassRole("alpha", 1, ("Combined",), ("A",), "Render Properties ▸ Film ▸ Transparent",
             file_output_names=("Alpha",), file_output_suffixes=("V",), view_layer_property="use_pass_combined"),
    PassRole("object_index", 1, ("Object Index", "IndexOB"), ("X",),
             "View Layer Properties ▸ Passes ▸ Data ▸ Object Index (Cycles)",
             file_output_names=("Object Index", "IndexOB"), file_output_suffixes=("V",),
             view_layer_property="use_pass_object_index", cycles_only=True),
    PassRole("emission", 3, ("Emission", "Emit"), ("R", "G", "B"),
             "View Layer Properties ▸ Passes ▸ Light ▸ Emission", view_layer_property="use_pass_emit"),
    PassRole("object_id", 1, (), (), "View Layer Properties ▸ Passes ▸ Cryptomatte ▸ Object",
             view_layer_property="use_pass_cryptomatte_object", cryptomatte="object",
             ui_name="Cryptomatte Object"),
    PassRole("material_id", 1, (), (), "View Layer Properties ▸ Passes ▸ Cryptomatte ▸ Material",
             view_layer_property="use_pass_cryptomatte_material", cryptomatte="material",
             ui_name="Cryptomatte Material"),
)

ROLES_BY_NAME: dict[str, PassRole] = {role.name: role for role in PASS_ROLES}

REQUIRED_ROLES: tuple[str, ...] = tuple(role.name for role in PASS_ROLES if role.required)

LIGHT_PARTS = ("light_direct", "light_indirect")
"""The passes that add up to the ``light`` role."""

PASSES_ROLES: dict[str, int] = {
    ("light" if role.name in LIGHT_PARTS else role.name): role.channels for role in PASS_ROLES
}
"""The roles a ``Passes`` holds (light is direct + indirect) and their channel counts, in table order."""

IDENTITY_ROLES: dict[str, str] = {role.name: role.cryptomatte for role in PASS_ROLES if role.cryptomatte}
"""Identity roles (one plane each) -> their Cryptomatte type: ``{"object_id": "object", ...}``."""

WHERE_TO_ENABLE: dict[str, str] = {
    **{role.name: role.where_to_enable for role in PASS_ROLES},
    "light": "View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Direct and Indirect",
}
