<?xml version="1.0"?>
<!--
  fwcli's X8 autopilot, in JSBSim's flight-control components so that it runs in the same C++
  step as the dynamics (a Python loop at 120 Hz would cost more than the airframe itself).
  Successive loop closure after Beard & McLain: course -> bank -> aileron; altitude -> pitch ->
  elevator; airspeed -> throttle. Python (fwcli.flight.autopilot) writes the commands and gains
  below and reads the integrators; everything here is inert while ap/engaged is 0, which keeps
  trim (which iterates the FCS) unaffected.

  Conventions: angles in rad; course is JSBSim's ground track, clockwise from north.
  +aileron rolls right, +elevator pitches nose down (see x8.xml).
-->
<system name="x8-autopilot">
  <property value="0">ap/engaged</property>
  <property value="-1">ap/integrator-trigger</property>  <!-- FGPID: 0 integrates, <0 resets -->
  <property value="0">ap/course-cmd-rad</property>
  <property value="0">ap/bank-mode</property>
  <property value="0">ap/bank-direct-rad</property>
  <property value="0">ap/altitude-cmd-m</property>
  <property value="30">ap/airspeed-cmd-mps</property>
  <property value="0.785398">ap/bank-limit-rad</property>
  <property value="0.261799">ap/pitch-limit-rad</property>
  <property value="0">ap/pitch-bias-rad</property>
  <property value="1.047198">ap/bank-rate-limit-rad_sec</property>
  <property value="1.5">ap/course-kp</property>
  <property value="0.5">ap/roll-kp</property>
  <property value="0.25">ap/roll-kd</property>
  <property value="1.5">ap/pitch-kp</property>
  <property value="0.2">ap/pitch-kd</property>
  <property value="0.06">ap/alt-kp</property>
  <property value="0.006">ap/alt-ki</property>
  <property value="0.1">ap/speed-kp</property>
  <property value="0.04">ap/speed-ki</property>

  <channel name="lateral">
    <!-- wrap(cmd - course) into (-pi, pi] -->
    <fcs_function name="ap/course-error-rad">
      <function>
        <atan2>
          <sin><difference><property>ap/course-cmd-rad</property><property>flight-path/psi-gt-rad</property></difference></sin>
          <cos><difference><property>ap/course-cmd-rad</property><property>flight-path/psi-gt-rad</property></difference></cos>
        </atan2>
      </function>
    </fcs_function>
    <!-- The bank to fly: from the course loop (ap/bank-mode 0) or given directly (1, for
         planners whose primitives are constant-bank arcs); clipped to the bank limit, and zero
         while disengaged so the rate limiter below starts from wings level. -->
    <fcs_function name="ap/bank-cmd-rad">
      <function>
        <product>
          <property>ap/engaged</property>
          <max>
            <product><value>-1</value><property>ap/bank-limit-rad</property></product>
            <min>
              <property>ap/bank-limit-rad</property>
              <sum>
                <product>
                  <difference><value>1</value><property>ap/bank-mode</property></difference>
                  <property>ap/course-kp</property><property>ap/course-error-rad</property>
                </product>
                <product><property>ap/bank-mode</property><property>ap/bank-direct-rad</property></product>
              </sum>
            </min>
          </max>
        </product>
      </function>
    </fcs_function>
    <!-- The X8's large Ixz couples roll into yaw (Gryte's tensor); a bank command that steps
         excites a violent Dutch roll, so the command is rate limited. -->
    <actuator name="ap/bank-cmd-limited-rad">
      <input>ap/bank-cmd-rad</input>
      <rate_limit>ap/bank-rate-limit-rad_sec</rate_limit>
    </actuator>
    <fcs_function name="ap/aileron-cmd-norm">
      <function>
        <product>
          <property>ap/engaged</property>
          <difference>
            <product><property>ap/roll-kp</property>
              <difference><property>ap/bank-cmd-limited-rad</property><property>attitude/phi-rad</property></difference>
            </product>
            <product><property>ap/roll-kd</property><property>velocities/p-rad_sec</property></product>
          </difference>
        </product>
      </function>
      <clipto><min>-1</min><max>1</max></clipto>
    </fcs_function>
  </channel>

  <channel name="longitudinal">
    <summer name="ap/altitude-error-m">
      <input>ap/altitude-cmd-m</input>
      <input>-position/h-sl-meters</input>
    </summer>
    <pid name="ap/altitude-pid">
      <input>ap/altitude-error-m</input>
      <kp>ap/alt-kp</kp>
      <ki type="rect">ap/alt-ki</ki>
      <trigger>ap/integrator-trigger</trigger>
    </pid>
    <fcs_function name="ap/pitch-cmd-rad">
      <function>
        <max>
          <product><value>-1</value><property>ap/pitch-limit-rad</property></product>
          <min>
            <property>ap/pitch-limit-rad</property>
            <sum><property>ap/pitch-bias-rad</property><property>ap/altitude-pid</property></sum>
          </min>
        </max>
      </function>
    </fcs_function>
    <fcs_function name="ap/elevator-cmd-norm">
      <function>
        <product>
          <property>ap/engaged</property>
          <sum>
            <product><property>ap/pitch-kp</property>
              <difference><property>attitude/theta-rad</property><property>ap/pitch-cmd-rad</property></difference>
            </product>
            <product><property>ap/pitch-kd</property><property>velocities/q-rad_sec</property></product>
          </sum>
        </product>
      </function>
      <clipto><min>-1</min><max>1</max></clipto>
    </fcs_function>

    <fcs_function name="ap/airspeed-error-mps">
      <function>
        <difference>
          <property>ap/airspeed-cmd-mps</property>
          <product><property>velocities/vt-fps</property><value>0.3048</value></product>
        </difference>
      </function>
    </fcs_function>
    <pid name="ap/airspeed-pid">
      <input>ap/airspeed-error-mps</input>
      <kp>ap/speed-kp</kp>
      <ki type="rect">ap/speed-ki</ki>
      <trigger>ap/integrator-trigger</trigger>
    </pid>
    <fcs_function name="ap/throttle-delta-norm">
      <function>
        <product><property>ap/engaged</property><property>ap/airspeed-pid</property></product>
      </function>
    </fcs_function>
  </channel>
</system>
