<!--
  ODIN (Omni-Directional Intelligent Navigator, University of Hawaii): a spherical AUV with
  eight thrusters. Units are SI throughout: m, kg, s, N, rad.

  Sources and derivations of every number are in assets/README.md; "assumption" there marks a
  value no public source gives. The hydrodynamics (buoyancy, damping, current, added mass) are
  NOT in this file: hydro.model.build_model() puts the added mass into the free joint's
  armature and sets the trim ballast from the hull mesh's volume, and hydro.forces applies the
  rest before every step. MuJoCo's own fluid model is off (density = viscosity = 0) so that it
  adds nothing on top.
-->
<mujoco model="odin">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <!-- timestep 1 ms, semi-implicit Euler: chosen by measurement, see README "Integrator". -->
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="thruster">
      <!-- thrust limit 50 N (assumption: Table 2's 20-25 N per axis stays attainable on all six
           axes at once), first-order lag with time constant 0.05 s (assumption). -->
      <general dyntype="filterexact" dynprm="0.05" gaintype="fixed" gainprm="1"
               biastype="none" ctrlrange="-50 50"/>
    </default>
  </default>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <mesh name="thruster_pod" file="thruster_pod.stl"/>
    <material name="hull_yellow" rgba="0.95 0.75 0.1 1"/>
    <material name="pod_grey" rgba="0.3 0.3 0.35 1"/>
  </asset>

  <worldbody>
    <!-- Body origin = hull centre = centre of buoyancy (CB). x forward, y left, z up. -->
    <body name="odin" pos="0 0 0">
      <freejoint name="root"/>
      <!-- Dry vehicle: 125 kg (paper); CG 0.02 m below CB (assumption: batteries low);
           inertia 0.4 m r^2 = 4.961 kg m^2 with r = 0.315 m (assumption: uniform sphere). -->
      <inertial pos="0 0 -0.02" mass="125" diaginertia="4.961 4.961 4.961"/>
      <geom name="hull" class="visual" type="mesh" mesh="hull" material="hull_yellow"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <!-- Horizontal thrusters 1-4 on the equator, radius 0.40 m, azimuth 45/135/225/315 deg,
           thrust axis (site z) tangential: surge, sway and yaw. Geometry is an assumption. -->
      <site name="thruster1" pos="0.282843 0.282843 0" zaxis="-0.707107 0.707107 0" size="0.02"/>
      <site name="thruster2" pos="-0.282843 0.282843 0" zaxis="-0.707107 -0.707107 0" size="0.02"/>
      <site name="thruster3" pos="-0.282843 -0.282843 0" zaxis="0.707107 -0.707107 0" size="0.02"/>
      <site name="thruster4" pos="0.282843 -0.282843 0" zaxis="0.707107 0.707107 0" size="0.02"/>
      <!-- Vertical thrusters 5-8 at the same azimuths, radius 0.40 m, 0.13 m below the equator
           (clear of the horizontal pods; the height does not enter the moment of a vertical
           force), thrust axis +z: heave, roll and pitch. -->
      <site name="thruster5" pos="0.282843 0.282843 -0.13" zaxis="0 0 1" size="0.02"/>
      <site name="thruster6" pos="-0.282843 0.282843 -0.13" zaxis="0 0 1" size="0.02"/>
      <site name="thruster7" pos="-0.282843 -0.282843 -0.13" zaxis="0 0 1" size="0.02"/>
      <site name="thruster8" pos="0.282843 -0.282843 -0.13" zaxis="0 0 1" size="0.02"/>

      <geom name="pod1" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="0.282843 0.282843 0" zaxis="-0.707107 0.707107 0"/>
      <geom name="pod2" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="-0.282843 0.282843 0" zaxis="-0.707107 -0.707107 0"/>
      <geom name="pod3" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="-0.282843 -0.282843 0" zaxis="0.707107 -0.707107 0"/>
      <geom name="pod4" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="0.282843 -0.282843 0" zaxis="0.707107 0.707107 0"/>
      <geom name="pod5" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="0.282843 0.282843 -0.13"/>
      <geom name="pod6" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="-0.282843 0.282843 -0.13"/>
      <geom name="pod7" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="-0.282843 -0.282843 -0.13"/>
      <geom name="pod8" class="visual" type="mesh" mesh="thruster_pod" material="pod_grey"
            pos="0.282843 -0.282843 -0.13"/>

      <!-- Trim ballast, low in the hull: rho V - m_dry = 1025 kg/m^3 * 0.126494 m^3 - 125 kg
           = 4.656 kg for neutral trim (V from assets/meshes/hull.stl). build_model()
           recomputes it from the mesh and the net-buoyancy parameter; a test checks this
           default against the mesh. -->
      <body name="trim_ballast" pos="0 0 -0.25">
        <inertial pos="0 0 0" mass="4.656" diaginertia="1e-4 1e-4 1e-4"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Each thruster pushes along its site's z axis; force [N] = act, the lagged command. -->
    <general name="thruster1" class="thruster" site="thruster1" gear="0 0 1 0 0 0"/>
    <general name="thruster2" class="thruster" site="thruster2" gear="0 0 1 0 0 0"/>
    <general name="thruster3" class="thruster" site="thruster3" gear="0 0 1 0 0 0"/>
    <general name="thruster4" class="thruster" site="thruster4" gear="0 0 1 0 0 0"/>
    <general name="thruster5" class="thruster" site="thruster5" gear="0 0 1 0 0 0"/>
    <general name="thruster6" class="thruster" site="thruster6" gear="0 0 1 0 0 0"/>
    <general name="thruster7" class="thruster" site="thruster7" gear="0 0 1 0 0 0"/>
    <general name="thruster8" class="thruster" site="thruster8" gear="0 0 1 0 0 0"/>
  </actuator>

  <!-- MuJoCo's own IMU on the imu site: angular rate [rad/s], specific force [m/s^2] and
       orientation [-]. Runs step with MuJoCo's sensors off (Simulator(mujoco_sensors=False)):
       none of them is read there, realistic sensing models its own instruments (hydro/sensing),
       and tests check that model against these. -->
  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accelerometer" site="imu"/>
    <framequat name="imu_orientation" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <!-- The paper's initial position [0, 1, 0] m, level, at rest. -->
    <key name="paper_start" qpos="0 1 0 1 0 0 0"/>
  </keyframe>
</mujoco>
