<!--
  Antagonistic PAM rig of the paper (Section 2.1, Figure 1): a pulley of radius R on a
  hinge, a link hanging from it with a load site, and two pneumatic artificial muscles
  (anterior, posterior) modelled as spatial tendons from fixed anchors that wrap the
  pulley, so that eq. 1 holds: y_A = y_N + R theta, y_P = y_N - R theta.

  Units are SI (m, kg, s, N, Pa). The muscle pressure is the actuator activation [Pa].
  Every value below is also a field of pamsim.plant.PlantParams, which is the single
  source: pamsim.plant.Plant rewrites the parameter-dependent fields through MjSpec and
  tests/test_mjcf.py checks that this file agrees with the PlantParams defaults.
  Sources are given beside each value; docs/plant.md explains every choice.
-->
<mujoco model="pam_rig">
  <compiler angle="radian" autolimits="true"/>

  <!-- timestep: physics_dt = ts / 5 with the paper's ts = 5 ms (Section 4.1).
       implicitfast: joint damping and stiffness integrated implicitly.
       The rig has no contacts: the link cannot reach anything in its range. -->
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="rig">
      <!-- joint range +-60 deg: beyond the 28 deg gait peak and 20 deg sines (Section 4.1) -->
      <!-- stiffness: the pressure-independent return spring [N m/rad], fitted by pamsim
           plant fit (under 30 % of the joint's stiffness at P0 = 0.2 MPa: the muscles
           carry the rest, pamsim.plant.stiffness) -->
      <!-- damping: joint viscous damping [N m s/rad], fitted by pamsim plant fit; the
           muscles' own damping is in their actuators' gain -->
      <!-- frictionloss: sharp Coulomb friction [N m], off (pamsim.plant.Plant adds the
           regularised friction F tanh(omega / omega_s) in qfrc_applied instead) -->
      <joint type="hinge" axis="0 1 0" range="-1.0471975512 1.0471975512"
        stiffness="2.5484" damping="1.3367" frictionloss="0" armature="0"/>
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
        <!-- gainprm: the Tondu-Lopez law's tangent in length at y_N and Table 1's
             P0 = 0.2 MPa (pamsim.plant.pam), F = (g0 + g1 L + g2 V) P + bias, tension
             negative; pamsim.plant sets gain and bias every period (the tangent in
             length and pressure), with the braid friction and the muscle's damping
             (g2). forcerange: a muscle only pulls; a slack one exerts nothing. -->
        <!-- dyntype filterexact: ITV2030 regulator as a first-order lag; dynprm = fill
             time constant 10 ms (ITV class responds within 0.1 s; kept <= 15 ms so the
             dead time stays in the transport delay, docs/plant.md); pamsim.plant
             switches to the exhaust time constant 15 ms (literature 1.5-2x slower)
             when the arriving command is below the pressure. ctrlrange/actrange
             0-0.9 MPa: ITV2030-212S set-pressure range [Pa]. delay: valve electronics
             and tube [s], fitted by pamsim plant fit (d = 22 samples, Table 2). -->
        <general dyntype="filterexact" dynprm="0.010" gaintype="affine"
          gainprm="0.0159559 -0.0305168 0" biastype="affine" biasprm="26.23393 0 0"
          ctrlrange="0 900000"
          actlimited="true" actrange="0 900000" forcerange="-20000 0" delay="0.098"
          nsample="100" interp="zoh"/>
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

  <actuator>
    <general name="anterior" class="pam" tendon="anterior"/>
    <general name="posterior" class="pam" tendon="posterior"/>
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
