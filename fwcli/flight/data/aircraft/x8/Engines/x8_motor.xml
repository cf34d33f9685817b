<?xml version="1.0"?>
<!--
  A zero-power placeholder motor. It exists only so that JSBSim creates the throttle properties
  that trim adjusts; the X8's thrust (Gryte's airspeed-dependent law) is the external force
  "thrust" in x8.xml. jsbsim_notes: electric_engine + direct gives a speed-independent thrust.
-->
<electric_engine name="x8_motor">
  <power unit="WATTS">0.0</power>
</electric_engine>
