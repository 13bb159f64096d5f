<!-- The room of degrees.xml written in radians with the z-y-x euler sequence (the first
     angle about z): 30° = 0.5235987755982988 rad, 20° = 0.3490658503988659 rad. -->
<mujoco model="room in radians">
  <compiler angle="radian" eulerseq="zyx"/>
  <default>
    <default class="wall">
      <geom type="box" rgba="0.8 0.8 0.75 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="room" euler="0.5235987755982988 0 0">
      <geom name="south" class="wall" size="2.62 0.06 0.6" pos="2 -0.06 0.6"/>
      <geom name="west" class="wall" size="0.06 4.06 0.6" pos="-0.56 4.06 0.6"/>
      <geom name="east" class="wall" size="0.06 4.06 0.6" pos="4.56 4.06 0.6"/>
      <geom name="far" class="wall" size="2.62 0.06 0.6" pos="2 8.18 0.6"/>
      <geom name="door_wall_a" class="wall" size="1.025 0.06 0.6" pos="0.525 5.06 0.6"/>
      <geom name="door_wall_b" class="wall" size="1.025 0.06 0.6" pos="3.475 5.06 0.6"/>
      <geom name="cabinet" type="box" size="0.3 0.2 0.5" pos="0.2 1.0 0.5"
            euler="0.3490658503988659 0 0"/>
      <geom name="table" type="cylinder" size="0.35 0.375" pos="3.9 0.6 0.375"/>
      <geom name="post" type="capsule" size="0.1 0.45" pos="3.9 4.4 0.55"/>
    </body>
  </worldbody>
</mujoco>
