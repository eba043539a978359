<mujoco model="icosahedron">
  <option gravity="0 0 -9.81" timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.5"/>
    <site name="hook0" pos="-0.18541019662496847 0 0.94999999999999996"/>
    <site name="hook1" pos="0.18541019662496847 0 0.94999999999999996"/>
    <site name="hook2" pos="0 -0.30000000000000004 0.87360679774997896"/>
    <site name="hook3" pos="0 0.30000000000000004 0.87360679774997896"/>
    <body name="bar0" pos="7.3257270829159771e-17 -0.10597783452858567 0.51708037749769786" quat="1 -1.4814865911901214e-18 8.6980958955542329e-17 -1.066077195004628e-16">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="1.0000000000000001e-05 0.0026766666666666675 0.0026766666666666675 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="-0.20000000000000001 0 0 0.20000000000000001 0 0"/>
      <site name="bar0_a" pos="-0.20000000000000001 0 0"/>
      <site name="bar0_b" pos="0.20000000000000001 0 0"/>
    </body>
    <body name="bar1" pos="1.1115911613800623e-16 0.10597783452858571 0.51708037749769786" quat="1 1.4814865911901232e-18 -6.3887781399408741e-19 3.4213496336271978e-17">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="1.0000000000000001e-05 0.0026766666666666675 0.0026766666666666675 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="-0.20000000000000001 0 0 0.20000000000000001 0 0"/>
      <site name="bar1_a" pos="-0.20000000000000001 0 0"/>
      <site name="bar1_b" pos="0.20000000000000001 0 0"/>
    </body>
    <body name="bar2" pos="7.7242057675716065e-17 1.6292160943054929e-17 0.41182714448024021" quat="1 5.0610845644867092e-17 0 -7.1038404817516919e-17">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="0.0026766666666666675 1.0000000000000001e-05 0.0026766666666666675 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="0 -0.20000000000000001 0 0 0.20000000000000001 0"/>
      <site name="bar2_a" pos="0 -0.20000000000000001 0"/>
      <site name="bar2_b" pos="0 0.20000000000000001 0"/>
    </body>
    <body name="bar3" pos="8.089283416674866e-17 1.4809974822460572e-18 0.62993764112569484" quat="1 8.1042748109913869e-18 0 -6.8272578108574883e-17">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="0.0026766666666666675 1.0000000000000001e-05 0.0026766666666666675 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="0 -0.20000000000000001 0 0 0.20000000000000001 0"/>
      <site name="bar3_a" pos="0 -0.20000000000000001 0"/>
      <site name="bar3_b" pos="0 0.20000000000000001 0"/>
    </body>
    <body name="bar4" pos="-0.10599584194915751 3.4882598344597306e-17 0.51756129441257614" quat="0.99998740386293949 9.8966628421342467e-18 -0.0050191747786317046 -3.0243499609222082e-33">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="0.0026766666666666675 0.0026766666666666675 1.0000000000000001e-05 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="0 0 -0.20000000000000001 0 0 0.19999999999999996"/>
      <site name="bar4_a" pos="0 0 -0.20000000000000001"/>
      <site name="bar4_b" pos="0 0 0.19999999999999996"/>
    </body>
    <body name="bar5" pos="0.1059958419491577 4.6030561403910328e-18 0.51756129441257626" quat="0.99998740386293949 5.2406478762546823e-17 0.0050191747786317124 4.5741412344296083e-34">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.2" fullinertia="0.0026766666666666675 0.0026766666666666675 1.0000000000000001e-05 0 0 0"/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.008" fromto="0 0 -0.20000000000000001 0 0 0.19999999999999996"/>
      <site name="bar5_a" pos="0 0 -0.20000000000000001"/>
      <site name="bar5_b" pos="0 0 0.19999999999999996"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="c0" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar0_a"/>
      <site site="bar2_a"/>
    </spatial>
    <spatial name="c1" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar0_a"/>
      <site site="bar3_a"/>
    </spatial>
    <spatial name="c2" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar0_a"/>
      <site site="bar4_a"/>
    </spatial>
    <spatial name="c3" stiffness="800" springlength="0 0.23485291572496">
      <site site="bar0_a"/>
      <site site="bar4_b"/>
    </spatial>
    <spatial name="c4" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar0_b"/>
      <site site="bar2_a"/>
    </spatial>
    <spatial name="c5" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar0_b"/>
      <site site="bar3_a"/>
    </spatial>
    <spatial name="c6" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar0_b"/>
      <site site="bar5_a"/>
    </spatial>
    <spatial name="c7" stiffness="800" springlength="0 0.23485291572496">
      <site site="bar0_b"/>
      <site site="bar5_b"/>
    </spatial>
    <spatial name="c8" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar1_a"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="c9" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar1_a"/>
      <site site="bar3_b"/>
    </spatial>
    <spatial name="c10" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar1_a"/>
      <site site="bar4_a"/>
    </spatial>
    <spatial name="c11" stiffness="800" springlength="0 0.23485291572496">
      <site site="bar1_a"/>
      <site site="bar4_b"/>
    </spatial>
    <spatial name="c12" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar1_b"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="c13" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar1_b"/>
      <site site="bar3_b"/>
    </spatial>
    <spatial name="c14" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar1_b"/>
      <site site="bar5_a"/>
    </spatial>
    <spatial name="c15" stiffness="800" springlength="0 0.23485291572496">
      <site site="bar1_b"/>
      <site site="bar5_b"/>
    </spatial>
    <spatial name="c16" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar2_a"/>
      <site site="bar4_a"/>
    </spatial>
    <spatial name="c17" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar2_a"/>
      <site site="bar5_a"/>
    </spatial>
    <spatial name="c18" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar2_b"/>
      <site site="bar4_a"/>
    </spatial>
    <spatial name="c19" stiffness="800" springlength="0 0.23485291572496006">
      <site site="bar2_b"/>
      <site site="bar5_a"/>
    </spatial>
    <spatial name="c20" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar3_a"/>
      <site site="bar4_b"/>
    </spatial>
    <spatial name="c21" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar3_a"/>
      <site site="bar5_b"/>
    </spatial>
    <spatial name="c22" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar3_b"/>
      <site site="bar4_b"/>
    </spatial>
    <spatial name="c23" stiffness="800" springlength="0 0.23485291572496003">
      <site site="bar3_b"/>
      <site site="bar5_b"/>
    </spatial>
    <spatial name="hang0" stiffness="800" springlength="0 0.24464973585011734">
      <site site="hook0"/>
      <site site="bar4_b"/>
    </spatial>
    <spatial name="hang1" stiffness="800" springlength="0 0.24464973585011734">
      <site site="hook1"/>
      <site site="bar5_b"/>
    </spatial>
    <spatial name="hang2" stiffness="800" springlength="0 0.25579532833888896">
      <site site="hook2"/>
      <site site="bar3_a"/>
    </spatial>
    <spatial name="hang3" stiffness="800" springlength="0 0.25579532833888896">
      <site site="hook3"/>
      <site site="bar3_b"/>
    </spatial>
  </tendon>
</mujoco>
