<!-- The stage of the glTF models' validation against Mitsuba 3 (crates/glint-io/tests/
     peers_guard.rs, `GLTF_MODELS`; references by tools/mitsuba_refs.py): a camera, a
     diffuse floor, a constant sky and a rectangle lamp, around a model at the origin about
     0.26 units tall (../shared's glTF WaterBottle, whose bottom is at y = -0.1302, the floor 0.0003 below). glint
     reads this file with its Mitsuba loader and adds the model as its glTF loader reads it;
     Mitsuba reads it with the model's triangles exported as PLY (tools/mitsuba_gltf.py)
     and the glTF metallic-roughness BSDF written from the spec added before </scene>. -->
<scene version="3.0.0">
    <default name="res" value="128"/>
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="0.2, 0.1, 0.52" target="0, 0.005, 0" up="0, 1, 0"/>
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
    <emitter type="constant">
        <rgb name="radiance" value="0.25, 0.3, 0.4"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.12"/>
            <lookat origin="-0.35, 0.45, 0.35" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12, 11, 9.5"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.5"/>
            <rotate x="1" angle="-90"/>
            <translate y="-0.1305"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>
</scene>
