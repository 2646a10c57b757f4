"""Small ROSS rotors and the general configs around them, for the finite-element engine tests only.

The rotors are built with ROSS's own elements (the reference for the
frequencies and unbalance responses is ROSS itself: ``run_campbell``,
``run_unbalance_response``). `write_config` puts one in a general config in
SI units: its bearings on the ground, one static ring far stiffer than the
rotor (its mode far above the speeds of interest) facing the station node
with a clearance no orbit reaches, so that the rotor alone answers.

`TabledOracle` is the speed-tabulated linear part written again in numpy: the
matrices at each speed of a table and a linear interpolation between them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: the static ring of `write_config`: mass (kg) and support stiffness (N/m): a mode at ~160 kHz
RING_MASS, RING_STIFFNESS = 1.0, 1e12
#: the station's clearance (mm): no linear orbit of the test rotors reaches it
FAR_CLEARANCE = 1e6


def small_rotor(rs):
    """A 7-node shaft with a gyroscopic disk, an anisotropic cross-coupled bearing and a speed-dependent one."""
    steel = rs.Material(name="Steel", rho=7810, E=211e9, G_s=81.2e9)
    shaft = [rs.ShaftElement(L=0.25, idl=0.0, odl=0.05, material=steel) for _ in range(6)]
    disks = [
        rs.DiskElement.from_geometry(n=2, material=steel, width=0.07, i_d=0.05, o_d=0.28),
        rs.DiskElement.from_geometry(n=5, material=steel, width=0.05, i_d=0.05, o_d=0.20),
    ]
    bearings = [
        rs.BearingElement(n=0, kxx=1e6, kyy=1.4e6, kxy=2e4, kyx=-2e4, cxx=1.2e3, cyy=1.0e3, tag="front"),
        rs.BearingElement(
            n=6,
            kxx=[1e6, 2e6, 3e6],
            kyy=[1.2e6, 2.0e6, 2.6e6],
            cxx=[1e3, 2e3, 3e3],
            cyy=[1e3, 2e3, 3e3],
            frequency=[0.0, 500.0, 1000.0],
            tag="rear",
        ),
    ]
    return rs.Rotor(shaft, disks, bearings)


def rigid_overhung(rs, a, L, m, Id, Ip, kA, kB, E=1e17):
    """A disk (``m``, ``Id``, ``Ip``) overhung by ``a`` ahead of bearing A, bearing B a span ``L`` behind.

    The shaft is nearly rigid (default E = 1e17 Pa) and nearly massless
    (1 kg/m^3), without shear, rotary inertia or gyroscopic terms of its own:
    the disk on two springs, whose critical speeds have a closed form.
    """
    rigid = rs.Material(name="Rigid", rho=1.0, E=E, G_s=0.4 * E)
    opts = dict(idl=0.0, odl=0.05, material=rigid, shear_effects=False, rotary_inertia=False, gyroscopic=False)
    shaft = [rs.ShaftElement(L=a, **opts), rs.ShaftElement(L=L, **opts)]
    disks = [rs.DiskElement(n=0, m=m, Id=Id, Ip=Ip)]
    bearings = [rs.BearingElement(n=1, kxx=kA, kyy=kA, cxx=0.0), rs.BearingElement(n=2, kxx=kB, kyy=kB, cxx=0.0)]
    return rs.Rotor(shaft, disks, bearings)


def write_config(
    folder: Path,
    rotor,
    station_node: int,
    unbalance_node: int,
    unbalance_kgm: float,
    phase_deg: float = 0.0,
    *,
    reference_mass: float = 100.0,
    reference_stiffness: float = 1e6,
    top_rpm: float = 6000.0,
    extra: str = "",
) -> Path:
    """Save ``rotor`` and a general SI config around it in ``folder``; return the config's path.

    The unbalance amount is ``m_u e / m_ref`` in mm (docs/config.md).
    """
    rotor.save(str(folder / "rotor.toml"))
    amount = unbalance_kgm / reference_mass * 1e3
    text = f"""formulation = "general"
[system]
units = "SI"
reference_mass = {reference_mass!r}
reference_stiffness = {reference_stiffness!r}
[rotor_model]
ross = "rotor.toml"
top_speed = {top_rpm!r}
[node.ring]
part = "static"
mass = {RING_MASS!r}
[spring.ring]
nodes = ["ring"]
stiffness = [{RING_STIFFNESS!r}, {RING_STIFFNESS!r}]
[contact.probe]
rotor = "shaft_{station_node}"
static = "ring"
clearance = {FAR_CLEARANCE!r}
stiffness = 1e6
[unbalance.u]
node = "shaft_{unbalance_node}"
amount = {amount!r}
phase = {phase_deg!r}
{extra}"""
    path = folder / "config.toml"
    path.write_text(text)
    return path


class TabledOracle:
    """``M q'' + C(Omega) q' + K(Omega) q = f``, ``K`` and ``C`` linearly interpolated in a speed table.

    ``speeds`` ascending; ``K_table[g]``, ``C_table[g]`` at ``speeds[g]``;
    beyond the ends the end interval is continued.
    """

    def __init__(self, speeds, K_table, C_table):
        self.speeds = np.asarray(speeds, dtype=float)
        self.K = np.asarray(K_table, dtype=float)
        self.C = np.asarray(C_table, dtype=float)

    def at(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        s = self.speeds
        if s.size == 1:
            return self.K[0], self.C[0]
        j = int(np.clip(np.searchsorted(s, omega, side="right") - 1, 0, s.size - 2))
        theta = (omega - s[j]) / (s[j + 1] - s[j])
        return self.K[j] + theta * (self.K[j + 1] - self.K[j]), self.C[j] + theta * (self.C[j + 1] - self.C[j])
