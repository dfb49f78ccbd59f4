<?xml version="1.0" encoding="utf-8"?>
<!-- cornell-spheres (scenes/cornell-spheres.toml) as a Mitsuba 3 scene: the Cornell box of
     cornell.md with a mirror sphere and a glass sphere. Walls are Mitsuba rectangles
     ([-1,1]^2 in z=0 facing +z) placed by rotate/translate; the light is scaled to 0.5 x 0.5.
     Render with `mitsuba cornell-spheres.xml` or `caustic render cornell-spheres.xml`. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="max_depth" value="-1"/>
    <default name="sphere_a" value="mirror"/>
    <default name="sphere_b" value="glass"/>

    <include filename="cornell-materials.xml"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1, 3.4" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="256"/>
            <integer name="height" value="256"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate y="2"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <translate value="0, 1, -1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="left">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1" y="1"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle" id="right">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate x="1" y="1"/>
        </transform>
        <ref id="green"/>
    </shape>
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale x="0.25" y="0.25"/>
            <rotate x="1" angle="90"/>
            <translate y="1.99"/>
        </transform>
        <ref id="black"/>
        <emitter type="area">
            <rgb name="radiance" value="17, 12, 4"/>
        </emitter>
    </shape>
    <shape type="sphere" id="sphereA">
        <point name="center" x="-0.45" y="0.4" z="-0.3"/>
        <float name="radius" value="0.4"/>
        <ref id="$sphere_a"/>
    </shape>
    <shape type="sphere" id="sphereB">
        <point name="center" x="0.45" y="0.4" z="0.25"/>
        <float name="radius" value="0.4"/>
        <ref id="$sphere_b"/>
    </shape>
</scene>
