<mujoco model="pam_rig scene">
  <include file="rig.xml"/>

  <!-- the viewer's default camera (mjv_defaultFreeCamera): it looks at center from
       1.5 extent away, down at elevation, from azimuth. The rig lies flat 1 m above the
       floor (rig.xml), the muscles towards -y, the link towards +y, and swings in the
       horizontal plane: seen from beyond the link's end and above, the muscles are at the
       top of the picture and the link hangs below the pulley, as in the paper's Figure 1 -->
  <statistic center="0 0 1.0" extent="0.9"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-90" elevation="-55"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 -1.5 2.5" dir="0 0.5 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
  </worldbody>
</mujoco>
