<!-- A user room written as people write MJCF: angles in degrees (the MJCF default, no
     <compiler> element), the whole room in a body turned by 30° about z, a cabinet turned
     by a further 20° of its own, a round table (cylinder) and a post (capsule), walls of a
     default class. Room frame: interior x -0.5…4.5, y 0…5; the door wall at y = 5…5.12
     with a 0.9 m doorway from x = 1.55 to 2.45; a room beyond, 3 m deep. -->
<mujoco model="room in degrees">
  <default>
    <default class="wall">
      <geom type="box" rgba="0.8 0.8 0.75 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="room" euler="0 0 30">
      <geom name="south" class="wall" size="2.62 0.06 0.6" pos="2 -0.06 0.6"/>
      <geom name="west" class="wall" size="0.06 4.06 0.6" pos="-0.56 4.06 0.6"/>
      <geom name="east" class="wall" size="0.06 4.06 0.6" pos="4.56 4.06 0.6"/>
      <geom name="far" class="wall" size="2.62 0.06 0.6" pos="2 8.18 0.6"/>
      <geom name="door_wall_a" class="wall" size="1.025 0.06 0.6" pos="0.525 5.06 0.6"/>
      <geom name="door_wall_b" class="wall" size="1.025 0.06 0.6" pos="3.475 5.06 0.6"/>
      <geom name="cabinet" type="box" size="0.3 0.2 0.5" pos="0.2 1.0 0.5" euler="0 0 20"/>
      <geom name="table" type="cylinder" size="0.35 0.375" pos="3.9 0.6 0.375"/>
      <geom name="post" type="capsule" size="0.1 0.45" pos="3.9 4.4 0.55"/>
    </body>
  </worldbody>
</mujoco>
