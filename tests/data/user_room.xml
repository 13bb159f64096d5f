<mujoco model="user room">
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1"/>
    <geom name="south" type="box" size="2.5 0.05 0.6" pos="2 -0.05 0.6"/>
    <geom name="west" type="box" size="0.05 4 0.6" pos="-0.55 3.5 0.6"/>
    <geom name="east" type="box" size="0.05 4 0.6" pos="4.55 3.5 0.6"/>
    <geom name="door_wall_a" type="box" size="1.05 0.06 0.6" pos="0.5 5.06 0.6"/>
    <geom name="door_wall_b" type="box" size="1.05 0.06 0.6" pos="3.5 5.06 0.6"/>
  </worldbody>
</mujoco>
