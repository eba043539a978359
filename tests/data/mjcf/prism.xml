<mujoco model="prism">
  <option gravity="0 0 -9.81" timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.5"/>
    <site name="hook0" pos="-0.15588457268119896 0.089999999999999983 0.55000000000000004"/>
    <site name="peg0" pos="0.23999999999999999 0 -0.10000000000000001"/>
    <site name="hook1" pos="-3.3065463576978531e-17 -0.17999999999999999 0.55000000000000004"/>
    <site name="peg1" pos="-0.11999999999999995 0.2078460969082653 -0.10000000000000001"/>
    <site name="hook2" pos="0.15588457268119901 0.089999999999999858 0.55000000000000004"/>
    <site name="peg2" pos="-0.12000000000000011 -0.20784609690826522 -0.10000000000000001"/>
    <body name="bar0" pos="0.01386347999331031 0.0011997506161396873 0.15431252622272434" quat="0.99807866137215029 0.038585409687702063 0.041087470370775467 0.025728809753647251">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="0.13995190528383289 -0.037499999999999992 -0.14999999999999999 -0.13995190528383289 0.037499999999999992 0.14999999999999999" density="800"/>
      <site name="bar0_a" pos="0.13995190528383289 -0.037499999999999992 -0.14999999999999999"/>
      <site name="bar0_b" pos="-0.13995190528383289 0.037499999999999992 0.14999999999999999"/>
    </body>
    <body name="bar1" pos="-0.0079707545084381874 0.011406250550994215 0.15431252622272434" quat="0.99807866137215029 -0.054875497962183072 0.012872209819592395 0.025728809753647237">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.037499999999999971 0.13995190528383289 -0.14999999999999999 0.037499999999999971 -0.13995190528383289 0.14999999999999999" density="800"/>
      <site name="bar1_a" pos="-0.037499999999999971 0.13995190528383289 -0.14999999999999999"/>
      <site name="bar1_b" pos="0.037499999999999971 -0.13995190528383289 0.14999999999999999"/>
    </body>
    <body name="bar2" pos="-0.0058927254848721786 -0.012606001167133948 0.15431252622272437" quat="0.99807866137215029 0.016290088274480991 -0.05395968019036796 0.025728809753647223">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.10245190528383295 -0.10245190528383283 -0.14999999999999999 0.10245190528383295 0.10245190528383283 0.14999999999999999" density="800"/>
      <site name="bar2_a" pos="-0.10245190528383295 -0.10245190528383283 -0.14999999999999999"/>
      <site name="bar2_b" pos="0.10245190528383295 0.10245190528383283 0.14999999999999999"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="bottom0" stiffness="500" springlength="0 0.24681724007856498">
      <site site="bar0_a"/>
      <site site="bar1_a"/>
    </spatial>
    <spatial name="top0" stiffness="500" springlength="0 0.24681724007856498">
      <site site="bar0_b"/>
      <site site="bar1_b"/>
    </spatial>
    <spatial name="side0" stiffness="500" springlength="0 0.3490522883466029">
      <site site="bar0_a"/>
      <site site="bar1_b"/>
    </spatial>
    <spatial name="bottom1" stiffness="500" springlength="0 0.24681724007856498">
      <site site="bar1_a"/>
      <site site="bar2_a"/>
    </spatial>
    <spatial name="top1" stiffness="500" springlength="0 0.24681724007856493">
      <site site="bar1_b"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="side1" stiffness="500" springlength="0 0.3490522883466029">
      <site site="bar1_a"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="bottom2" stiffness="500" springlength="0 0.24681724007856504">
      <site site="bar2_a"/>
      <site site="bar0_a"/>
    </spatial>
    <spatial name="top2" stiffness="500" springlength="0 0.24681724007856504">
      <site site="bar2_b"/>
      <site site="bar0_b"/>
    </spatial>
    <spatial name="side2" stiffness="500" springlength="0 0.34905228834660285">
      <site site="bar2_a"/>
      <site site="bar0_b"/>
    </spatial>
    <spatial name="hang0" stiffness="500" springlength="0 0.2392038879282693">
      <site site="hook0"/>
      <site site="bar0_b"/>
    </spatial>
    <spatial name="hang0x" stiffness="500" springlength="0 0.36100000000000004">
      <site site="hook1"/>
      <site site="bar0_b"/>
    </spatial>
    <spatial name="guy0" stiffness="500" springlength="0 0.12780942844720025">
      <site site="peg0"/>
      <site site="bar0_a"/>
    </spatial>
    <spatial name="hang1" stiffness="500" springlength="0 0.2392038879282693">
      <site site="hook1"/>
      <site site="bar1_b"/>
    </spatial>
    <spatial name="hang1x" stiffness="500" springlength="0 0.36099999999999999">
      <site site="hook2"/>
      <site site="bar1_b"/>
    </spatial>
    <spatial name="guy1" stiffness="500" springlength="0 0.12780942844720025">
      <site site="peg1"/>
      <site site="bar1_a"/>
    </spatial>
    <spatial name="hang2" stiffness="500" springlength="0 0.2392038879282693">
      <site site="hook2"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="hang2x" stiffness="500" springlength="0 0.36100000000000004">
      <site site="hook0"/>
      <site site="bar2_b"/>
    </spatial>
    <spatial name="guy2" stiffness="500" springlength="0 0.12780942844720025">
      <site site="peg2"/>
      <site site="bar2_a"/>
    </spatial>
  </tendon>
</mujoco>
