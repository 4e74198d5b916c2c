<mujoco model="delta">
  <worldbody>
    <body name="arm0" pos="1.2246467991473533e-17 0.2 0.0">
      <joint name="motor0" type="hinge" axis="-1.0 6.123233995736766e-17 0.0" damping="0.1" armature="0.005"/>
      <geom type="capsule" fromto="0 0 0 1.3257190484061336e-17 0.21650635094610968 -0.12499999999999999" size="0.015" mass="0.4"/>
      <geom type="capsule" fromto="0.040000000000000015 0.21650635094610968 -0.12499999999999999 -0.03999999999999999 0.21650635094610968 -0.12499999999999999" size="0.01" mass="0.05"/>
        <body name="rod0l" pos="-0.03999999999999999 0.21650635094610968 -0.12499999999999999" zaxis="-4.080371177757543e-17 -0.6663751835383812 -0.7456166003813144">
          <joint name="ball0l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end0l" pos="0 0 0.55"/>
        </body>
        <body name="rod0r" pos="0.040000000000000015 0.21650635094610968 -0.12499999999999999" zaxis="-4.080371177757543e-17 -0.6663751835383812 -0.7456166003813144">
          <joint name="ball0r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end0r" pos="0 0 0.55"/>
        </body>
    </body>
    <body name="arm1" pos="-0.17320508075688773 -0.10000000000000003 0.0">
      <joint name="motor1" type="hinge" axis="0.5000000000000001 -0.8660254037844386 0.0" damping="0.1" armature="0.005"/>
      <geom type="capsule" fromto="0 0 0 -0.1875 -0.10825317547305487 -0.12499999999999999" size="0.015" mass="0.4"/>
      <geom type="capsule" fromto="-0.20750000000000002 -0.07361215932167732 -0.12499999999999999 -0.16749999999999998 -0.1428941916244324 -0.12499999999999999" size="0.01" mass="0.05"/>
        <body name="rod1l" pos="-0.16749999999999998 -0.1428941916244324 -0.12499999999999999" zaxis="0.5770978373957559 0.33318759176919066 -0.7456166003813144">
          <joint name="ball1l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end1l" pos="0 0 0.55"/>
        </body>
        <body name="rod1r" pos="-0.20750000000000002 -0.07361215932167732 -0.12499999999999999" zaxis="0.5770978373957559 0.33318759176919066 -0.7456166003813144">
          <joint name="ball1r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end1r" pos="0 0 0.55"/>
        </body>
    </body>
    <body name="arm2" pos="0.17320508075688767 -0.10000000000000009 0.0">
      <joint name="motor2" type="hinge" axis="0.5000000000000004 0.8660254037844384 0.0" damping="0.1" armature="0.005"/>
      <geom type="capsule" fromto="0 0 0 0.18749999999999994 -0.10825317547305494 -0.12499999999999999" size="0.015" mass="0.4"/>
      <geom type="capsule" fromto="0.16749999999999993 -0.14289419162443248 -0.12499999999999999 0.20749999999999996 -0.07361215932167739 -0.12499999999999999" size="0.01" mass="0.05"/>
        <body name="rod2l" pos="0.20749999999999996 -0.07361215932167739 -0.12499999999999999" zaxis="-0.5770978373957558 0.3331875917691909 -0.7456166003813144">
          <joint name="ball2l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end2l" pos="0 0 0.55"/>
        </body>
        <body name="rod2r" pos="0.16749999999999993 -0.14289419162443248 -0.12499999999999999" zaxis="-0.5770978373957558 0.3331875917691909 -0.7456166003813144">
          <joint name="ball2r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.008" mass="0.1"/>
          <site name="end2r" pos="0 0 0.55"/>
        </body>
    </body>
    <body name="plate" pos="0.0 0.0 -0.5350891302097229">
      <freejoint name="plate"/>
      <geom type="cylinder" size="0.060000000000000005 0.01" mass="0.5"/>
      <site name="p0l" pos="-0.04 0.05 0.0"/><site name="p0r" pos="0.04 0.05 0.0"/><site name="p1l" pos="-0.02330127018922193 -0.059641016151377554 0.0"/><site name="p1r" pos="-0.06330127018922194 0.009641016151377538 0.0"/><site name="p2l" pos="0.06330127018922194 0.009641016151377517 0.0"/><site name="p2r" pos="0.0233012701892219 -0.05964101615137756 0.0"/>
      <site name="tcp" pos="0 0 -0.03"/>
    </body>
  </worldbody>
  <equality><connect site1="end0l" site2="p0l"/><connect site1="end0r" site2="p0r"/><connect site1="end1l" site2="p1l"/><connect site1="end1r" site2="p1r"/><connect site1="end2l" site2="p2l"/><connect site1="end2r" site2="p2r"/></equality>
  <actuator><motor name="m0" joint="motor0" gear="3.0"/><motor name="m1" joint="motor1" gear="3.0"/><motor name="m2" joint="motor2" gear="3.0"/></actuator>
</mujoco>
