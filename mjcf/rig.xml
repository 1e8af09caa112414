<!--
  Antagonistic PAM rig of the paper (Section 2.1, Figure 1): a pulley of radius R on a
  hinge, a link hanging from it with a load site, and two pneumatic artificial muscles
  (anterior, posterior) modelled as spatial tendons from fixed anchors that wrap the
  pulley, so that eq. 1 holds: y_A = y_N + R theta, y_P = y_N - R theta.

  Units are SI (m, kg, s, N, Pa). The muscle pressure is the actuator activation [Pa]:
  set data.ctrl to the two commanded pressures [Pa] and step. The muscles' force law,
  hysteresis, damping and valves, the return spring and the joint's regularised friction
  are MuJoCo engine plugins (pamsim.muscle, pamsim.joint: mjcf/plugin/pam.c); load their
  library first, mujoco.mj_loadPluginLibrary(pamsim.mjcf.plugin_library()).
  Every value below is also a field of pamsim.plant.PlantParams, which is the single
  source: pamsim.plant.Plant rewrites the parameter-dependent fields through MjSpec and
  tests/test_mjcf.py checks that this file agrees with the PlantParams defaults (the
  plugins' config keys are PlantParams field names). Sources are given beside each
  value; docs/plant.md explains every choice.
-->
<mujoco model="pam_rig">
  <compiler angle="radian" autolimits="true"/>

  <extension>
    <!-- the muscles: one instance for both (they are alike, Section 2.2); the values are
         PlantParams' (docs/plant.md gives each source) -->
    <plugin plugin="pamsim.muscle">
      <instance name="muscles">
        <config key="muscle_diameter_m" value="0.0254"/>
        <config key="braid_angle_deg" value="20.0"/>
        <config key="tondu_k" value="1.0"/>
        <config key="tondu_k_rise" value="0.23656"/>
        <config key="tondu_k_pressure_mpa" value="1.4089"/>
        <config key="deflated_length_m" value="0.5588"/>
        <config key="nominal_length_m" value="0.381"/>
        <config key="valve_tau_fill_s" value="0.01"/>
        <config key="valve_tau_exhaust_s" value="0.015"/>
        <config key="hysteresis_frac" value="0.018798"/>
        <config key="hysteresis_scale" value="1.0"/>
        <config key="hysteresis_weights" value="0.5 0.3 0.2"/>
        <config key="hysteresis_preslip_m" value="0.003 0.01 0.03"/>
        <config key="muscle_damping_ns_per_m_mpa" value="1528.0"/>
      </instance>
    </plugin>
    <!-- the joint: the return spring and the regularised friction of braid and bearing -->
    <plugin plugin="pamsim.joint">
      <instance name="joint">
        <config key="joint" value="pulley"/>
        <config key="return_stiffness_nm_per_rad" value="2.5484"/>
        <config key="return_linear_share" value="1.0"/>
        <config key="return_saturation_deg" value="30.0"/>
        <config key="tanh_friction_nm" value="0.30777"/>
        <config key="tanh_friction_rate_rad_s" value="0.7"/>
      </instance>
    </plugin>
  </extension>

  <!-- timestep: physics_dt = ts / 5 with the paper's ts = 5 ms (Section 4.1).
       implicitfast: joint damping and stiffness integrated implicitly.
       The rig has no contacts: the link cannot reach anything in its range. -->
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="rig">
      <!-- joint range +-60 deg: beyond the 28 deg gait peak and 20 deg sines (Section 4.1) -->
      <!-- stiffness 0: the return spring is the pamsim.joint plugin's (linear or
           saturating, return_* above) -->
      <!-- damping: joint viscous damping [N m s/rad], fitted by pamsim plant fit; the
           muscles' own damping is the pamsim.muscle plugin's -->
      <!-- frictionloss: sharp Coulomb friction [N m], off (the pamsim.joint plugin adds
           the regularised friction F tanh(omega / omega_s) instead) -->
      <joint type="hinge" axis="0 1 0" range="-1.0471975512 1.0471975512"
        stiffness="0" damping="1.3367" frictionloss="0" armature="0"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
      <default class="wrap">
        <!-- the wrapping cylinder only guides the tendons; it carries no mass -->
        <geom type="cylinder" group="3" contype="0" conaffinity="0" mass="0"
          rgba="0.5 0.5 0.5 0.3"/>
      </default>
      <default class="anchor">
        <site type="sphere" size="0.006" group="2" rgba="0.9 0.9 0.2 1"/>
      </default>
      <default class="pam">
        <!-- width: drawn at the muscle diameter, 1.0 in (Section 2.1) -->
        <tendon width="0.0127" rgba="0.85 0.35 0.2 1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="aluminium" rgba="0.75 0.77 0.8 1"/>
    <material name="steel" rgba="0.35 0.37 0.4 1"/>
    <!-- used by the load mass pamsim.plant adds at the load site -->
    <material name="load" rgba="0.2 0.3 0.8 1"/>
  </asset>

  <worldbody>
    <!-- frame: mounted flat on a table 1.0 m above the floor (chosen; Figure 1b gives no
         size), turned so the joint axis is vertical: gravity exerts no torque on the
         joint and the link swings in a horizontal plane (docs/plant.md) -->
    <body name="base" pos="0 0 1.0" euler="1.5707963268 0 0" childclass="rig">
      <geom name="frame_top" class="visual" type="box" pos="0 0 0.50" size="0.06 0.04 0.01"
        material="steel"/>
      <geom name="frame_post" class="visual" type="box" pos="0 -0.06 0.25" size="0.01 0.01 0.26"
        material="steel"/>
      <!-- muscle anchors above the pulley tangent points x = +-R (R = 0.03 m, chosen);
           height 0.481 m = y_N (15 in, Table 1) + 0.1 m of cable. y = +-0.015 m keeps
           each tendon in one plane, so the wrap is a planar arc. -->
      <site name="anterior_anchor" class="anchor" pos="0.03 0.015 0.481"/>
      <site name="posterior_anchor" class="anchor" pos="-0.03 -0.015 0.481"/>
      <!-- side sites: fixed in the frame, they keep each tendon on its own side of the
           pulley (anterior on +x, posterior on -x) over the whole joint range -->
      <site name="anterior_side" pos="0.05 0.015 -0.03" size="0.002" group="4"/>
      <site name="posterior_side" pos="-0.05 -0.015 -0.03" size="0.002" group="4"/>
      <!-- pulley: radius R = 0.03 m (chosen, Figure 1a), aluminium, 0.3 kg (chosen) -->
      <body name="pulley">
        <joint name="pulley"/>
        <geom name="pulley_disc" class="visual" type="cylinder" size="0.03 0.025"
          zaxis="0 1 0" mass="0.3" material="aluminium"/>
        <geom name="pulley_wrap" class="wrap" size="0.03 0.03" zaxis="0 1 0"/>
        <!-- tendon attachments at the bottom of the pulley, 0.1 mm outside the wrap
             cylinder (MuJoCo needs the site outside it); the wrap angle is 90 deg at
             theta = 0 and stays in (0, 180) deg over the joint range -->
        <site name="anterior_attach" class="anchor" pos="0 0.015 -0.0301" size="0.003"/>
        <site name="posterior_attach" class="anchor" pos="0 -0.015 -0.0301" size="0.003"/>
        <!-- link: bar with a leg dummy, 0.45 m long (chosen), pointing away from the
             muscles at theta = 0; mass fitted by pamsim plant fit for the torque per
             inertia of Table 2 (1.9503 kg) -->
        <body name="link">
          <geom name="link_bar" class="visual" type="capsule" fromto="0 0 0 0 0 -0.45"
            size="0.02" mass="1.9503" material="aluminium"/>
          <!-- load site 0.15 m from the axis (chosen, docs/plant.md): pamsim.plant adds
               the load mass here (0 kg or 2.5 kg, Section 4.1, or any mass) -->
          <site name="load" pos="0 0 -0.15" size="0.01" group="2" rgba="0.2 0.3 0.8 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="anterior" class="pam">
      <site site="anterior_anchor"/>
      <geom geom="pulley_wrap" sidesite="anterior_side"/>
      <site site="anterior_attach"/>
    </spatial>
    <spatial name="posterior" class="pam">
      <site site="posterior_anchor"/>
      <geom geom="pulley_wrap" sidesite="posterior_side"/>
      <site site="posterior_attach"/>
    </spatial>
  </tendon>

  <!-- the muscles' valves: ctrlrange 0-0.9 MPa, the ITV2030-212S set-pressure range
       [Pa] (the pressure, lagging a command in that range, stays in it); delay: valve electronics and tube [s], fitted by pamsim plant fit
       (d = 22 samples, Table 2), held in MuJoCo's own history buffer (nsample covers the
       delay at the 1 ms step); the plugin owns the pressure (actdim 1) and reads the
       delayed command; forcerange: a muscle only pulls -->
  <actuator>
    <plugin name="anterior" instance="muscles" tendon="anterior" actdim="1"
      ctrlrange="0 900000" forcerange="-20000 0"
      delay="0.098" nsample="100" interp="zoh"/>
    <plugin name="posterior" instance="muscles" tendon="posterior" actdim="1"
      ctrlrange="0 900000" forcerange="-20000 0"
      delay="0.098" nsample="100" interp="zoh"/>
  </actuator>

  <sensor>
    <jointpos name="theta" joint="pulley"/>
    <jointvel name="omega" joint="pulley"/>
    <tendonpos name="anterior_length" tendon="anterior"/>
    <tendonpos name="posterior_length" tendon="posterior"/>
    <actuatorfrc name="anterior_force" actuator="anterior"/>
    <actuatorfrc name="posterior_force" actuator="posterior"/>
  </sensor>

  <keyframe>
    <!-- home: theta = 0, both muscles at P0 = 0.2 MPa (Table 1) -->
    <key name="home" qpos="0" act="200000 200000" ctrl="200000 200000"/>
  </keyframe>
</mujoco>
