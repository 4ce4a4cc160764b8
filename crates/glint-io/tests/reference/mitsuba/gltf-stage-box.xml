<!-- gltf-stage.xml scaled for a model about 1 unit across at the origin (../shared's glTF
     BoxTextured, [-0.5, 0.5]^3; the floor 0.0005 below it): the same sky, a lamp and a
     camera placed for its size. See gltf-stage.xml. -->
<scene version="3.0.0">
    <default name="res" value="128"/>
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="1.5, 1.1, 2.3" target="0, -0.05, 0" up="0, 1, 0"/>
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
            <scale value="0.45"/>
            <lookat origin="-1.4, 1.8, 1.4" target="0, 0, 0" up="0, 1, 0"/>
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
            <scale value="6"/>
            <rotate x="1" angle="-90"/>
            <translate y="-0.5005"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>
</scene>
