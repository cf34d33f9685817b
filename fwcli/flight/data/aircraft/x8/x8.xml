<?xml version="1.0"?>
<!--
  Skywalker X8 flying wing for JSBSim 1.3.3, written for fwcli.

  Every number comes from K. Gryte, R. Hann, M. Alam, J. Rohac, T. A. Johansen, T. I. Fossen,
  "Aerodynamic modeling of the Skywalker X8 Fixed-Wing Unmanned Aerial Vehicle", ICUAS 2018,
  as published in the authors' companion parameter file (krisgry/x8, x8_param.mat) and its
  simulator (simX8.m, forces.m). Elevon limits and rate limit: eivindeb/pyfly pyfly_config.json.
  fwcli collects them with their sources in shared/reference/x8_facts.yaml.

  Model form (Gryte, forces.m):
    lift and drag in stability axes (rotated by alpha only), side force on body y;
    JSBSim 1.3.3 negates the X and Z entries of a STABILITY-frame axis itself, so those axes
    carry +D and +L (checked: with them the 18 m/s trim gives Gryte's alpha and throttle);
    CL = CL0 + CLa a + CLq c/(2V) q + CLde de
    CD = CD0 + CDa1 a + CDa2 a^2 + CDb1 b + CDb2 b^2 + CDde de^2      (signed beta, de squared)
    Cm = Cm0 + Cma a + Cmq c/(2V) q + Cmde de
    CY, Cl, Cn = Cb b + Cp b/(2V) p + Cr b/(2V) r + Cda da              (no rudder)
  Inertia: Gryte's tensor has -Jxz off the diagonal; negated_crossproduct_inertia="false" with
  ixz = +0.9343 reproduces it (J13 = -0.934 in get_mass_balance().get_J()).
  Thrust (Gryte after Beard & McLain's Aerosonde): Vd = Va + dt (k_motor - Va),
    T = 0.5 rho S_prop C_prop Vd (Vd - Va), k_motor = 40 m/s, C_prop = 1.0, S_prop = 0.1018 m^2.
    It falls with airspeed and vanishes at 40 m/s, so 30 m/s is a genuine trim point.
  Linear aerodynamics only: no stall model (cruise alpha stays within a few degrees).
  No ground contacts: fwcli checks collisions itself.
-->
<fdm_config name="x8" version="2.0" release="BETA">
  <fileheader>
    <author>fwcli</author>
    <description>Skywalker X8 flying wing, Gryte et al. (ICUAS 2018) coefficients</description>
    <reference refID="Gryte2018" author="Gryte, Hann, Alam, Rohac, Johansen, Fossen"
               title="Aerodynamic modeling of the Skywalker X8 Fixed-Wing UAV" date="2018"/>
  </fileheader>

  <metrics>
    <wingarea unit="M2">0.75</wingarea>
    <wingspan unit="M">2.1</wingspan>
    <chord unit="M">0.357143</chord>
    <htailarea unit="M2">0</htailarea>
    <htailarm unit="M">0</htailarm>
    <vtailarea unit="M2">0</vtailarea>
    <vtailarm unit="M">0</vtailarm>
    <location name="AERORP" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </metrics>

  <mass_balance negated_crossproduct_inertia="false">
    <ixx unit="KG*M2">1.229</ixx>
    <iyy unit="KG*M2">0.1702</iyy>
    <izz unit="KG*M2">0.8808</izz>
    <ixz unit="KG*M2">0.9343</ixz>
    <emptywt unit="KG">3.364</emptywt>
    <location name="CG" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>

  <ground_reactions/>

  <propulsion>
    <engine file="x8_motor">
      <thruster file="direct">
        <location unit="M"><x>0</x><y>0</y><z>0</z></location>
        <orient unit="DEG"><roll>0</roll><pitch>0</pitch><yaw>0</yaw></orient>
      </thruster>
    </engine>
  </propulsion>

  <external_reactions>
    <!-- Gryte's thrust law, evaluated in SI and returned in lbf (JSBSim's force unit). -->
    <property value="40.0">propulsion/x8/k-motor-mps</property>
    <property value="1.0">propulsion/x8/c-prop</property>
    <property value="0.1017876">propulsion/x8/s-prop-m2</property>
    <force name="thrust" frame="BODY">
      <function>
        <product>
          <value>0.224809</value>  <!-- N to lbf -->
          <value>0.5</value>
          <property>atmosphere/rho-slugs_ft3</property>
          <value>515.379</value>   <!-- slug/ft3 to kg/m3 -->
          <property>propulsion/x8/s-prop-m2</property>
          <property>propulsion/x8/c-prop</property>
          <!-- Vd = Va + dt (k - Va) -->
          <sum>
            <product><property>velocities/vt-fps</property><value>0.3048</value></product>
            <product>
              <property>fcs/throttle-total-norm</property>
              <difference>
                <property>propulsion/x8/k-motor-mps</property>
                <product><property>velocities/vt-fps</property><value>0.3048</value></product>
              </difference>
            </product>
          </sum>
          <!-- Vd - Va = dt (k - Va) -->
          <property>fcs/throttle-total-norm</property>
          <difference>
            <property>propulsion/x8/k-motor-mps</property>
            <product><property>velocities/vt-fps</property><value>0.3048</value></product>
          </difference>
        </product>
      </function>
      <location unit="M"><x>0</x><y>0</y><z>0</z></location>
      <direction><x>1</x><y>0</y><z>0</z></direction>
    </force>
  </external_reactions>

  <system file="x8_autopilot"/>

  <flight_control name="x8-elevons">
    <channel name="throttle">
      <!-- Trim sets throttle-cmd-norm; the autopilot adds its correction on top. -->
      <summer name="fcs/throttle-total-norm">
        <input>fcs/throttle-cmd-norm</input>
        <input>ap/throttle-delta-norm</input>
        <clipto><min>0</min><max>1</max></clipto>
      </summer>
    </channel>
    <channel name="pitch">
      <summer name="fcs/pitch-sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <input>ap/elevator-cmd-norm</input>
        <clipto><min>-1</min><max>1</max></clipto>
      </summer>
    </channel>
    <channel name="roll">
      <summer name="fcs/roll-sum">
        <input>fcs/aileron-cmd-norm</input>
        <input>fcs/roll-trim-cmd-norm</input>
        <input>ap/aileron-cmd-norm</input>
        <clipto><min>-1</min><max>1</max></clipto>
      </summer>
    </channel>
    <channel name="elevons">
      <!-- Normalised commands span +-30 deg of surface; left = pitch + roll, right = pitch - roll. -->
      <summer name="fcs/elevon-left-cmd-rad">
        <input>fcs/pitch-sum</input>
        <input>fcs/roll-sum</input>
        <gain>0.523599</gain>
      </summer>
      <summer name="fcs/elevon-right-cmd-rad">
        <input>fcs/pitch-sum</input>
        <input>-fcs/roll-sum</input>
        <gain>0.523599</gain>
      </summer>
      <!-- pyfly: elevons -30..+35 deg, 200 deg/s -->
      <actuator name="fcs/elevon-left-pos-rad">
        <input>fcs/elevon-left-cmd-rad</input>
        <rate_limit>3.4907</rate_limit>
        <clipto><min>-0.523599</min><max>0.610865</max></clipto>
      </actuator>
      <actuator name="fcs/elevon-right-pos-rad">
        <input>fcs/elevon-right-cmd-rad</input>
        <rate_limit>3.4907</rate_limit>
        <clipto><min>-0.523599</min><max>0.610865</max></clipto>
      </actuator>
      <!-- Effective elevator and aileron seen by the aerodynamics: de = (L + R) / 2, da = (L - R) / 2. -->
      <summer name="fcs/elevator-pos-rad">
        <input>fcs/elevon-left-pos-rad</input>
        <input>fcs/elevon-right-pos-rad</input>
        <gain>0.5</gain>
      </summer>
      <summer name="fcs/aileron-pos-rad">
        <input>fcs/elevon-left-pos-rad</input>
        <input>-fcs/elevon-right-pos-rad</input>
        <gain>0.5</gain>
      </summer>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="X" frame="STABILITY">
      <function name="aero/force/drag">
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <value>0.019700</value>
            <product><value>0.079091</value><property>aero/alpha-rad</property></product>
            <product><value>1.055470</value><property>aero/alpha-rad</property><property>aero/alpha-rad</property></product>
            <product><value>-0.005843</value><property>aero/beta-rad</property></product>
            <product><value>0.147812</value><property>aero/beta-rad</property><property>aero/beta-rad</property></product>
            <product><value>0.063347</value><property>fcs/elevator-pos-rad</property><property>fcs/elevator-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="Y" frame="STABILITY">
      <function name="aero/force/side">
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <product><value>-0.223872</value><property>aero/beta-rad</property></product>
            <product><value>-0.137355</value><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>0.083869</value><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>0.043276</value><property>fcs/aileron-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="Z" frame="STABILITY">
      <function name="aero/force/lift">
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <value>0.086736</value>
            <product><value>4.020328</value><property>aero/alpha-rad</property></product>
            <product><value>3.87</value><property>aero/ci2vel</property><property>velocities/q-aero-rad_sec</property></product>
            <product><value>0.278074</value><property>fcs/elevator-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="ROLL">
      <function name="aero/moment/roll">
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product><value>-0.084896</value><property>aero/beta-rad</property></product>
            <product><value>-0.404198</value><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>0.055521</value><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>0.120188</value><property>fcs/aileron-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <value>0.02275</value>
            <product><value>-0.4629</value><property>aero/alpha-rad</property></product>
            <product><value>-1.301237</value><property>aero/ci2vel</property><property>velocities/q-aero-rad_sec</property></product>
            <product><value>-0.2292</value><property>fcs/elevator-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="YAW">
      <function name="aero/moment/yaw">
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product><value>0.0283</value><property>aero/beta-rad</property></product>
            <product><value>0.0043655</value><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>-0.072</value><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>-0.00339</value><property>fcs/aileron-pos-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
