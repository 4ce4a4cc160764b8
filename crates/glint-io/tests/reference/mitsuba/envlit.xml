<!-- An environment-lit scene for the validation of glint's CPU and GPU path tracers against
     Mitsuba 3 (crates/glint-io/tests/peers_guard.rs; reference rendered by
     tools/mitsuba_refs.py, whose envlit_sky made envlit-sky.pfm: 64x32, a sky gradient and a
     soft sun): a diffuse floor, a diffuse, a rough conductor and a plastic sphere, lit only
     by the map, which both renderers importance-sample. -->
<scene version="3.0.0">
    <default name="res" value="128"/>
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 5.2" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="envlit-sky.pfm"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-1.3, 0.6, 0"/>
        <float name="radius" value="0.6"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.3, 0.2"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0, 0.6, -0.3"/>
        <float name="radius" value="0.6"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.25"/>
            <rgb name="eta" value="0.2, 0.45, 1.4"/>
            <rgb name="k" value="3.6, 2.4, 1.8"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="1.3, 0.6, 0"/>
        <float name="radius" value="0.6"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.7"/>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
</scene>
