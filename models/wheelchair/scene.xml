<mujoco model="wheelchair scene">
  <!-- Menagerie-style scene: the chair on a plain floor. Rooms with doorways are
       assembled in code (twin.scene, dm_control.mjcf); this file is for a quick look:
       python -m mujoco.viewer --mjcf models/wheelchair/scene.xml -->
  <include file="wheelchair.xml"/>
  <statistic center="0.3 0 0.5" extent="2"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.55 0.5 0.45"
             rgb2="0.5 0.45 0.4" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" group="2"
          contype="1" conaffinity="1"/>
  </worldbody>
</mujoco>
