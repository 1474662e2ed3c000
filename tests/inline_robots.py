"""Small robots built inline for the tests (imported by test modules: ``pythonpath = tests``)."""

from __future__ import annotations


def hanging_urdf(span: float = 0.0, mass: float = 6.0, height: float = 10.0) -> str:
    """A mass [kg] on a vertical prismatic joint ``z``, an anchor frame at (span, 0, height) [m].

    Route one cable ``("anchor_link", "slider")`` to hang the mass from it.
    """
    return f"""<robot name="hang">
      <link name="world"/>
      <link name="slider"><inertial><mass value="{mass}"/><origin xyz="0 0 0"/>
        <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="anchor_link"/>
      <joint name="z" type="prismatic"><parent link="world"/><child link="slider"/>
        <axis xyz="0 0 1"/><limit lower="-100" upper="100" effort="1e9" velocity="10"/></joint>
      <joint name="anchor_fix" type="fixed"><parent link="world"/><child link="anchor_link"/>
        <origin xyz="{span} 0 {height}"/></joint>
    </robot>"""
