"""Prints the complex index of refraction (eta, k per RGB channel) of each of Mitsuba 3's
named conductors as its scalar_rgb variant holds it (the spectral tables turned into RGB
by Mitsuba, read back with mi.traverse). This is the table `CONDUCTOR_IOR` of
crates/caustic-core/src/formats/mitsuba/bsdf.rs (Mitsuba 3.9.1), and the source of the
presets of crates/caustic-core/src/material/conductor.rs.

    python3 bench/peers/mitsuba/conductor_ior.py
"""

import mitsuba as mi

mi.set_variant("scalar_rgb")
NAMES = ["a-C", "Ag", "Al", "AlAs", "Au", "Be", "Cr", "CsI", "Cu", "Cu2O",
         "CuO", "d-C", "Hg", "HgTe", "Ir", "K", "Li", "MgO", "Mo", "Na_palik", "Nb", "Ni_palik",
         "Rh", "Se", "SiC", "SnTe", "Ta", "Te", "ThF4", "TiC", "TiN", "TiO2", "VC", "V_palik",
         "VN", "W"]
for name in NAMES:
    p = mi.traverse(mi.load_dict({"type": "conductor", "material": name}))
    eta, k = p["eta.value"], p["k.value"]
    fmt = lambda c: ", ".join(f"{float(c[i]):.6}" for i in range(3))
    print(f'("{name}", [{fmt(eta)}], [{fmt(k)}]),')
