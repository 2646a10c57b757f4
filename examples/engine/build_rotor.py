"""Build the LP rotor of a turbofan-like engine with ROSS and save it as ``fan_rotor.toml``.

Run from anywhere: ``python examples/engine/build_rotor.py`` (needs ``pip install 'rubdyn[ross]'``).

The rotor (SI units, the axis from the fan backwards):

- an overhung fan (about 420 kg with its blades, polar inertia 95 kg m^2) at node 0,
  on a stiff stub shaft to the fan bearing (#1, node 2), which is SOFT: its fuse has
  failed, as after a fan-blade-off, and only the squeeze film's centring spring holds it;
- the booster (low-pressure compressor, 160 kg) at node 3 with its seal, bearing #2
  (roller) at node 4;
- a slender hollow LP shaft through the core to the low-pressure turbine (300 kg) at
  the last node, with bearing #5 just ahead of it, whose squeeze-film damper
  stiffens and damps more with speed (coefficients given at three speeds, which ROSS
  interpolates).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import ross as rs

HERE = Path(__file__).resolve().parent
RPM = 2.0 * np.pi / 60.0  # rad/s per rpm

steel = rs.Material(name="Maraging", rho=8000.0, E=190e9, G_s=73e9)
titanium = rs.Material(name="Ti64", rho=4430.0, E=114e9, G_s=44e9)

# stub shaft fan -> bearing 2 (large, short), then the LP shaft (hollow, long)
stub = [rs.ShaftElement(L=0.22, idl=0.16, odl=0.24, material=titanium) for _ in range(4)]
lp = [rs.ShaftElement(L=0.30, idl=0.075, odl=0.105, material=steel) for _ in range(7)]
shaft = stub + lp
last = len(shaft)

disks = [
    rs.DiskElement(n=0, m=420.0, Id=52.0, Ip=95.0, tag="fan"),
    rs.DiskElement(n=3, m=160.0, Id=6.5, Ip=11.0, tag="booster"),
    rs.DiskElement(n=last, m=300.0, Id=11.0, Ip=19.0, tag="lpt"),
]

speeds = np.array([300.0, 2500.0, 5500.0]) * RPM  # where the damper's coefficients were measured
bearings = [
    # bearing #1 after its fuse failed: the squeeze film's centring spring alone
    rs.BearingElement(n=2, kxx=4.0e6, kyy=4.0e6, cxx=2.0e4, cyy=2.0e4, tag="fan_bearing"),
    rs.BearingElement(n=4, kxx=1.5e8, kyy=1.5e8, cxx=3.0e3, cyy=3.0e3, tag="booster_bearing"),
    rs.BearingElement(
        n=last - 1,
        kxx=[3.0e7, 4.0e7, 6.0e7],
        kyy=[3.0e7, 4.2e7, 6.5e7],
        cxx=[6.0e4, 4.5e4, 3.0e4],
        cyy=[6.0e4, 4.5e4, 3.0e4],
        frequency=speeds,
        tag="lpt_bearing",
    ),
]

rotor = rs.Rotor(shaft, disks, bearings, tag="LP rotor")

if __name__ == "__main__":
    out = HERE / "fan_rotor.toml"
    rotor.save(str(out))
    print(f"wrote {out}: {len(rotor.nodes)} nodes, {rotor.m:.0f} kg")
