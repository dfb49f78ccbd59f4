<?xml version="1.0" encoding="utf-8"?>
<!-- The materials of cornell.md (scenes/cornell-spheres.toml), included by cornell-spheres.xml. -->
<scene version="3.0.0">
    <bsdf type="twosided" id="white">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.725, 0.725, 0.725"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="red">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="green">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
        </bsdf>
    </bsdf>
    <!-- Black: Mitsuba gives an emitter without a BSDF a 0.5 grey diffuse one. -->
    <bsdf type="diffuse" id="black">
        <rgb name="reflectance" value="0"/>
    </bsdf>
    <!-- material "none": eta 0, k 1, a perfect mirror at every angle. -->
    <bsdf type="twosided" id="mirror">
        <bsdf type="conductor">
            <string name="material" value="none"/>
        </bsdf>
    </bsdf>
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <!-- Approximate mappings, for the second comparison (sphere_a=rough, sphere_b=plastic):
         caustic turns them into a Phong glossy reflector and a Phong plastic, warned. -->
    <bsdf type="twosided" id="rough">
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="plastic">
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.1, 0.3, 0.6"/>
            <float name="alpha" value="0.1"/>
        </bsdf>
    </bsdf>
    <!-- Microfacet models that caustic maps exactly (GGX, for sphere_a=gold,
         sphere_b=roughglass): rough gold and rough glass, alpha 0.2. -->
    <bsdf type="twosided" id="gold">
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <string name="material" value="Au"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </bsdf>
    <bsdf type="roughdielectric" id="roughglass">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.2"/>
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
</scene>
