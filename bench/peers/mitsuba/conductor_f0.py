"""Prints the normal-incidence reflectance of each of Mitsuba 3's named conductors, as
Mitsuba's scalar_rgb variant evaluates it (a `conductor` BSDF sampled for a ray along the
normal: the weight is the Fresnel reflectance of its spectral eta/k turned into RGB). This is
the table `CONDUCTOR_F0` of crates/caustic-core/src/formats/mitsuba/bsdf.rs (Mitsuba 3.9.1).

    python3 bench/peers/mitsuba/conductor_f0.py
"""

import mitsuba as mi

mi.set_variant("scalar_rgb")
NAMES = ["none", "a-C", "Ag", "Al", "AlAs", "AlSb", "Au", "Be", "Cr", "CsI", "Cu", "Cu2O",
         "CuO", "d-C", "Hg", "HgTe", "Ir", "K", "Li", "MgO", "Mo", "Na_palik", "Nb", "Ni_palik",
         "Rh", "Se", "SiC", "SnTe", "Ta", "Te", "ThF4", "TiC", "TiN", "TiO2", "VC", "V_palik",
         "VN", "W"]
for name in NAMES:
    bsdf = mi.load_dict({"type": "conductor", "material": name})
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    _, w = bsdf.sample(mi.BSDFContext(), si, 0.5, mi.Point2f(0.5, 0.5))
    # AlSb comes out NaN in red (its data leaves the RGB gamut); caustic leaves it out.
    print(f'("{name}", [{w[0]:.4f}, {w[1]:.4f}, {w[2]:.4f}]),')
