<mujoco model="column">
  <option gravity="0 0 -9.81" timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.5"/>
    <body name="base" pos="0 0 0">
      <geom type="cylinder" size="0.3 0.01" pos="0 0 -0.05" mass="5"/>
      <site name="collar0" pos="0.216 0 0.080000000000000002"/>
      <site name="stay0" pos="0 -0.216 0.20000000000000001"/>
      <site name="collar1" pos="-0.10799999999999994 0.18706148721743876 0.080000000000000002"/>
      <site name="stay1" pos="0.18706148721743876 0.10799999999999994 0.20000000000000001"/>
      <site name="collar2" pos="-0.1080000000000001 -0.18706148721743868 0.080000000000000002"/>
      <site name="stay2" pos="-0.18706148721743868 0.1080000000000001 0.20000000000000001"/>
    </body>
    <body name="s0b0" pos="0.045750528032646044 0.072824999067668178 0.13540994216444149" quat="0.97927538404846315 -0.1255879027360928 0.086542588421747807 -0.13325832533972751">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="0.11196152422706632 -0.029999999999999995 -0.125 -0.11196152422706632 0.029999999999999995 0.125" mass="0.05"/>
      <site name="s0b0_a" pos="0.11196152422706632 -0.029999999999999995 -0.125"/>
      <site name="s0b0_b" pos="-0.11196152422706632 0.029999999999999995 0.125"/>
    </body>
    <body name="s0b1" pos="0.021808007308789689 0.053962502831187378 0.15376332084799385" quat="0.97633488526256895 -0.16864631637390695 0.078197429869864499 0.11051594344069089">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.029999999999999975 0.11196152422706632 -0.125 0.029999999999999975 -0.11196152422706632 0.125" mass="0.07"/>
      <site name="s0b1_a" pos="-0.029999999999999975 0.11196152422706632 -0.125"/>
      <site name="s0b1_b" pos="0.029999999999999975 -0.11196152422706632 0.125"/>
    </body>
    <body name="s0b2" pos="0.055944019200190633 0.040580842522399262 0.14658068522480555" quat="0.96482689092997531 -0.19485975507995024 0.17602925223005031 0.012347013724319457">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.081961524227066374 -0.081961524227066263 -0.125 0.081961524227066374 0.081961524227066263 0.125" mass="0.09"/>
      <site name="s0b2_a" pos="-0.081961524227066374 -0.081961524227066263 -0.125"/>
      <site name="s0b2_b" pos="0.081961524227066374 0.081961524227066263 0.125"/>
    </body>
    <body name="s1b0" pos="0.0022895686370071403 0.14668364369704048 0.10454576766389029" quat="0.1944358846341771 -0.78170736906066474 0.57718698643682131 -0.13410241836282408">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="0.081961524227066318 0.081961524227066318 -0.125 -0.081961524227066318 -0.081961524227066318 0.125" mass="0.05"/>
      <site name="s1b0_a" pos="0.081961524227066318 0.081961524227066318 -0.125"/>
      <site name="s1b0_b" pos="-0.081961524227066318 -0.081961524227066318 0.125"/>
    </body>
    <body name="s1b1" pos="0.034159656829658512 0.13107562628910685 0.095461191432467452" quat="0.3941033291942389 0.38349918389583482 0.82234777703225048 -0.14613375886276936">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.11196152422706632 0.029999999999999985 -0.125 0.11196152422706632 -0.029999999999999985 0.125" mass="0.07"/>
      <site name="s1b1_a" pos="-0.11196152422706632 0.029999999999999985 -0.125"/>
      <site name="s1b1_b" pos="0.11196152422706632 -0.029999999999999985 0.125"/>
    </body>
    <body name="s1b2" pos="0.0031446843893491935 0.11739307373285468 0.085930751299556352" quat="0.78475194962696238 -0.49290413772208697 -0.33089989980451523 0.17808746413627585">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="0.02999999999999994 -0.11196152422706634 -0.125 -0.029999999999999936 0.11196152422706634 0.125" mass="0.09"/>
      <site name="s1b2_a" pos="0.02999999999999994 -0.11196152422706634 -0.125"/>
      <site name="s1b2_b" pos="-0.029999999999999936 0.11196152422706634 0.125"/>
    </body>
    <body name="s2b0" pos="0.03151611089453453 0.22987647940825406 -0.26879588834202639" quat="0.39102950482667814 0.66817450991034311 -0.38331534701454162 -0.50369444646948147">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.029999999999999975 0.11196152422706632 -0.125 0.029999999999999975 -0.11196152422706632 0.125" mass="0.05"/>
      <site name="s2b0_a" pos="-0.029999999999999975 0.11196152422706632 -0.125"/>
      <site name="s2b0_b" pos="0.029999999999999975 -0.11196152422706632 0.125"/>
    </body>
    <body name="s2b1" pos="0.0063613040907676242 0.25487707435528451 -0.26520662400590544" quat="0.74324053051179528 -0.57305518904160668 0.2919300100253589 0.18433158536622893">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="-0.081961524227066374 -0.081961524227066263 -0.125 0.081961524227066374 0.081961524227066263 0.125" mass="0.07"/>
      <site name="s2b1_a" pos="-0.081961524227066374 -0.081961524227066263 -0.125"/>
      <site name="s2b1_b" pos="0.081961524227066374 0.081961524227066263 0.125"/>
    </body>
    <body name="s2b2" pos="0.040799084980517701 0.26316570676695578 -0.26026905496292962" quat="0.093246389201445665 0.51197059760823938 -0.6040861869804024 0.60354875261658081">
      <freejoint/>
      <geom type="capsule" contype="2" conaffinity="1" size="0.01" fromto="0.11196152422706632 -0.029999999999999999 -0.125 -0.11196152422706632 0.029999999999999999 0.125" mass="0.09"/>
      <site name="s2b2_a" pos="0.11196152422706632 -0.029999999999999999 -0.125"/>
      <site name="s2b2_b" pos="-0.11196152422706632 0.029999999999999999 0.125"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="s0top0" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s0b0_b"/>
      <site site="s0b1_b"/>
    </spatial>
    <spatial name="s0side0" stiffness="1500" springlength="0 0.28705095366502442">
      <site site="s0b0_a"/>
      <site site="s0b1_b"/>
    </spatial>
    <spatial name="s0cross0" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s0b1_a"/>
      <site site="s0b0_b"/>
    </spatial>
    <spatial name="s0bottom0" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s0b0_a"/>
      <site site="s0b1_a"/>
    </spatial>
    <spatial name="s0top1" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s0b1_b"/>
      <site site="s0b2_b"/>
    </spatial>
    <spatial name="s0side1" stiffness="1500" springlength="0 0.28705095366502442">
      <site site="s0b1_a"/>
      <site site="s0b2_b"/>
    </spatial>
    <spatial name="s0cross1" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s0b2_a"/>
      <site site="s0b1_b"/>
    </spatial>
    <spatial name="s0bottom1" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s0b1_a"/>
      <site site="s0b2_a"/>
    </spatial>
    <spatial name="s0top2" stiffness="1500" springlength="0 0.19745379206285205">
      <site site="s0b2_b"/>
      <site site="s0b0_b"/>
    </spatial>
    <spatial name="s0side2" stiffness="1500" springlength="0 0.28705095366502437">
      <site site="s0b2_a"/>
      <site site="s0b0_b"/>
    </spatial>
    <spatial name="s0cross2" stiffness="1500" springlength="0 0.24472130619305474">
      <site site="s0b0_a"/>
      <site site="s0b2_b"/>
    </spatial>
    <spatial name="s0bottom2" stiffness="1500" springlength="0 0.19745379206285202">
      <site site="s0b2_a"/>
      <site site="s0b0_a"/>
    </spatial>
    <spatial name="s1top0" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s1b0_b"/>
      <site site="s1b1_b"/>
    </spatial>
    <spatial name="s1side0" stiffness="1500" springlength="0 0.28705095366502437">
      <site site="s1b0_a"/>
      <site site="s1b1_b"/>
    </spatial>
    <spatial name="s1cross0" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s1b1_a"/>
      <site site="s1b0_b"/>
    </spatial>
    <spatial name="s1bottom0" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s1b0_a"/>
      <site site="s1b1_a"/>
    </spatial>
    <spatial name="s1tie0" stiffness="1500" springlength="0 0.17099999999999999">
      <site site="s1b0_a"/>
      <site site="s0b0_b"/>
    </spatial>
    <spatial name="s1tie0x" stiffness="1500" springlength="0 0.22748787285296138">
      <site site="s1b0_a"/>
      <site site="s0b1_b"/>
    </spatial>
    <spatial name="s1top1" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s1b1_b"/>
      <site site="s1b2_b"/>
    </spatial>
    <spatial name="s1side1" stiffness="1500" springlength="0 0.28705095366502442">
      <site site="s1b1_a"/>
      <site site="s1b2_b"/>
    </spatial>
    <spatial name="s1cross1" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s1b2_a"/>
      <site site="s1b1_b"/>
    </spatial>
    <spatial name="s1bottom1" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s1b1_a"/>
      <site site="s1b2_a"/>
    </spatial>
    <spatial name="s1tie1" stiffness="1500" springlength="0 0.17099999999999999">
      <site site="s1b1_a"/>
      <site site="s0b1_b"/>
    </spatial>
    <spatial name="s1tie1x" stiffness="1500" springlength="0 0.2274878728529614">
      <site site="s1b1_a"/>
      <site site="s0b2_b"/>
    </spatial>
    <spatial name="s1top2" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s1b2_b"/>
      <site site="s1b0_b"/>
    </spatial>
    <spatial name="s1side2" stiffness="1500" springlength="0 0.28705095366502431">
      <site site="s1b2_a"/>
      <site site="s1b0_b"/>
    </spatial>
    <spatial name="s1cross2" stiffness="1500" springlength="0 0.24472130619305474">
      <site site="s1b0_a"/>
      <site site="s1b2_b"/>
    </spatial>
    <spatial name="s1bottom2" stiffness="1500" springlength="0 0.19745379206285202">
      <site site="s1b2_a"/>
      <site site="s1b0_a"/>
    </spatial>
    <spatial name="s1tie2" stiffness="1500" springlength="0 0.17099999999999996">
      <site site="s1b2_a"/>
      <site site="s0b2_b"/>
    </spatial>
    <spatial name="s1tie2x" stiffness="1500" springlength="0 0.22748787285296135">
      <site site="s1b2_a"/>
      <site site="s0b0_b"/>
    </spatial>
    <spatial name="s2top0" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s2b0_b"/>
      <site site="s2b1_b"/>
    </spatial>
    <spatial name="s2side0" stiffness="1500" springlength="0 0.28705095366502442">
      <site site="s2b0_a"/>
      <site site="s2b1_b"/>
    </spatial>
    <spatial name="s2cross0" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s2b1_a"/>
      <site site="s2b0_b"/>
    </spatial>
    <spatial name="s2bottom0" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s2b0_a"/>
      <site site="s2b1_a"/>
    </spatial>
    <spatial name="s2tie0" stiffness="1500" springlength="0 0.17099999999999999">
      <site site="s2b0_a"/>
      <site site="s1b0_b"/>
    </spatial>
    <spatial name="s2tie0x" stiffness="1500" springlength="0 0.22748787285296135">
      <site site="s2b0_a"/>
      <site site="s1b1_b"/>
    </spatial>
    <spatial name="s2top1" stiffness="1500" springlength="0 0.19745379206285205">
      <site site="s2b1_b"/>
      <site site="s2b2_b"/>
    </spatial>
    <spatial name="s2side1" stiffness="1500" springlength="0 0.28705095366502437">
      <site site="s2b1_a"/>
      <site site="s2b2_b"/>
    </spatial>
    <spatial name="s2cross1" stiffness="1500" springlength="0 0.24472130619305474">
      <site site="s2b2_a"/>
      <site site="s2b1_b"/>
    </spatial>
    <spatial name="s2bottom1" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s2b1_a"/>
      <site site="s2b2_a"/>
    </spatial>
    <spatial name="s2tie1" stiffness="1500" springlength="0 0.17100000000000004">
      <site site="s2b1_a"/>
      <site site="s1b1_b"/>
    </spatial>
    <spatial name="s2tie1x" stiffness="1500" springlength="0 0.22748787285296135">
      <site site="s2b1_a"/>
      <site site="s1b2_b"/>
    </spatial>
    <spatial name="s2top2" stiffness="1500" springlength="0 0.19745379206285196">
      <site site="s2b2_b"/>
      <site site="s2b0_b"/>
    </spatial>
    <spatial name="s2side2" stiffness="1500" springlength="0 0.28705095366502437">
      <site site="s2b2_a"/>
      <site site="s2b0_b"/>
    </spatial>
    <spatial name="s2cross2" stiffness="1500" springlength="0 0.24472130619305479">
      <site site="s2b0_a"/>
      <site site="s2b2_b"/>
    </spatial>
    <spatial name="s2bottom2" stiffness="1500" springlength="0 0.19745379206285199">
      <site site="s2b2_a"/>
      <site site="s2b0_a"/>
    </spatial>
    <spatial name="s2tie2" stiffness="1500" springlength="0 0.17099999999999999">
      <site site="s2b2_a"/>
      <site site="s1b2_b"/>
    </spatial>
    <spatial name="s2tie2x" stiffness="1500" springlength="0 0.22748787285296138">
      <site site="s2b2_a"/>
      <site site="s1b0_b"/>
    </spatial>
    <spatial name="collar0" stiffness="1500" springlength="0 0.11871579507378115">
      <site site="collar0"/>
      <site site="s0b0_a"/>
    </spatial>
    <spatial name="stay0" stiffness="1500" springlength="0 0.30199841059184401">
      <site site="stay0"/>
      <site site="s0b0_a"/>
    </spatial>
    <spatial name="collar1" stiffness="1500" springlength="0 0.11871579507378115">
      <site site="collar1"/>
      <site site="s0b1_a"/>
    </spatial>
    <spatial name="stay1" stiffness="1500" springlength="0 0.30199841059184401">
      <site site="stay1"/>
      <site site="s0b1_a"/>
    </spatial>
    <spatial name="collar2" stiffness="1500" springlength="0 0.11871579507378113">
      <site site="collar2"/>
      <site site="s0b2_a"/>
    </spatial>
    <spatial name="stay2" stiffness="1500" springlength="0 0.30199841059184401">
      <site site="stay2"/>
      <site site="s0b2_a"/>
    </spatial>
  </tendon>
</mujoco>
