<!-- A Cornell box with a mirror and a glass sphere, in Mitsuba 3's XML (written for glint's
     examples after the layout of Mitsuba's own cbox scene; rectangles instead of OBJ meshes).
     Render: glint render scenes/cbox-spheres.xml (Mitsuba: mi.load_file). -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>
    <sensor type="perspective">
        <string name="fov_axis" value="smaller"/>
        <float name="fov" value="39.3077"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="256"/>
            <integer name="height" value="256"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.885809, 0.698859, 0.666422"/></bsdf>
    <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.105421, 0.37798, 0.076425"/></bsdf>
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.570068, 0.0430135, 0.0443706"/></bsdf>
    <bsdf type="dielectric" id="glass"/>
    <bsdf type="conductor" id="mirror"/>

    <shape type="rectangle">
        <transform name="to_world"><scale value="0.25, 0.2, 1"/><rotate x="1" angle="90"/><translate value="0, 0.99, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="18.387, 13.9873, 6.75357"/></emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><translate value="0, -1, 0"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/><translate value="0, 1, 0"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><translate value="0, 0, -1"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="-90"/><translate value="1, 0, 0"/></transform>
        <ref id="green"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="90"/><translate value="-1, 0, 0"/></transform>
        <ref id="red"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.335" y="-0.7" z="0.38"/>
        <float name="radius" value="0.3"/>
        <ref id="glass"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.7" z="-0.3"/>
        <float name="radius" value="0.3"/>
        <ref id="mirror"/>
    </shape>
</scene>
