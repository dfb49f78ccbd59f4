<?xml version="1.0" encoding="utf-8"?>
<!-- scenes/sky-spheres.toml's spheres, with a mirror for its glossy one, under an envmap
     turned 60 degrees about +y and scaled by 1.5 (scenes/env/sky.hdr): checks that
     caustic's import of `envmap` (filename, scale, to_world) lights the scene as Mitsuba
     does. Render with `mitsuba sky-envmap.xml` or `caustic render sky-envmap.xml`. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="-1"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="42"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1.7, 7.4" target="0, 0.55, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="240"/>
            <integer name="height" value="135"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="envmap">
        <string name="filename" value="../../../../scenes/env/sky.hdr"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world">
            <rotate y="1" angle="60"/>
        </transform>
    </emitter>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="80"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.55, 0.55, 0.52"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1.45" y="0.7" z="0.3"/>
        <float name="radius" value="0.7"/>
        <bsdf type="dielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1.0"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.7" z="-0.6"/>
        <float name="radius" value="0.7"/>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.45" y="0.7" z="0.3"/>
        <float name="radius" value="0.7"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.3, 0.2"/></bsdf>
    </shape>
</scene>
