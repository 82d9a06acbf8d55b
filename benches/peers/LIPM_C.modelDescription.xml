<?xml version="1.0" encoding="UTF-8"?>
<!-- The hand-written C LIPM peer (benches/peers/lipm_fmu.c): the variables and value references
     of ipm's LIPM.fmu that it implements. Written for benches/run.sh; not generated. -->
<fmiModelDescription fmiVersion="2.0" modelName="LIPM_C" guid="{5e1c1b0a-7c1d-4c59-9a55-1c0b4e3c2a11}"
  description="LIPM with the ankle strategy, hand-written C peer of ipm's LIPM.fmu" generationTool="hand-written" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="LIPM_C" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canBeInstantiatedOnlyOncePerProcess="false"/>
  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="robot.m_c" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="7.0" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="robot.m_thigh" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1.5" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="robot.m_shin" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Real start="1.5" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="robot.m_foot" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="0.5" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="robot.lump_legs" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="1.0" min="0" max="1.0"/></ScalarVariable>
    <ScalarVariable name="robot.zc" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0.45" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.z_min" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="0.40" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.z_max" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Real start="0.50" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.l0" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real start="0.50" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.l_thigh" valueReference="9" causality="parameter" variability="fixed" initial="exact"><Real start="0.28" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.l_shin" valueReference="10" causality="parameter" variability="fixed" initial="exact"><Real start="0.28" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.foot_length" valueReference="11" causality="parameter" variability="fixed" initial="exact"><Real start="0.10" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.ankle_from_heel" valueReference="12" causality="parameter" variability="fixed" initial="exact"><Real start="0.05" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.foot_width" valueReference="13" causality="parameter" variability="fixed" initial="exact"><Real start="0.06" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.flywheel_inertia" valueReference="14" causality="parameter" variability="fixed" initial="exact"><Real start="0.08" min="0" max="1e3"/></ScalarVariable>
    <ScalarVariable name="robot.pendulum_com" valueReference="15" causality="parameter" variability="fixed" initial="exact"><Real start="0.25" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.pendulum_inertia" valueReference="16" causality="parameter" variability="fixed" initial="exact"><Real start="0.2916666666666667" min="0" max="1e3"/></ScalarVariable>
    <ScalarVariable name="robot.swing_lift" valueReference="17" causality="parameter" variability="fixed" initial="exact"><Real start="0.05" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.swing_foot_x" valueReference="18" causality="parameter" variability="fixed" initial="exact"><Real start="0.0" min="-10" max="10"/></ScalarVariable>
    <ScalarVariable name="robot.g" valueReference="19" causality="parameter" variability="fixed" initial="exact"><Real start="9.81" min="0" max="100"/></ScalarVariable>
    <ScalarVariable name="limits.tau_max" valueReference="20" causality="parameter" variability="fixed" initial="exact"><Real start="5.0" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="limits.theta_max" valueReference="21" causality="parameter" variability="fixed" initial="exact"><Real start="0.6" min="0" max="3.1"/></ScalarVariable>
    <ScalarVariable name="limits.zdd_max" valueReference="22" causality="parameter" variability="fixed" initial="exact"><Real start="0.07" min="0" max="100"/></ScalarVariable>
    <ScalarVariable name="control.k_dcm" valueReference="23" causality="parameter" variability="fixed" initial="exact"><Real start="2.0" min="0" max="1e3"/></ScalarVariable>
    <ScalarVariable name="control.return_omega" valueReference="24" causality="parameter" variability="fixed" initial="exact"><Real start="3.0" min="0" max="1e3"/></ScalarVariable>
    <ScalarVariable name="control.rest_tol" valueReference="25" causality="parameter" variability="fixed" initial="exact"><Real start="1e-3" min="0" max="1.0"/></ScalarVariable>
    <ScalarVariable name="sim.dt" valueReference="26" causality="parameter" variability="fixed" initial="exact"><Real start="1e-3" min="1e-6" max="0.1"/></ScalarVariable>
    <ScalarVariable name="sim.horizon" valueReference="27" causality="parameter" variability="fixed" initial="exact"><Real start="10.0" min="0" max="1e4"/></ScalarVariable>
    <ScalarVariable name="init.x0" valueReference="28" causality="parameter" variability="fixed" initial="exact"><Real start="0" min="-0.5" max="0.5"/></ScalarVariable>
    <ScalarVariable name="init.xd0" valueReference="29" causality="parameter" variability="fixed" initial="exact"><Real start="0.15" min="-0.5" max="0.5"/></ScalarVariable>
    <ScalarVariable name="strategy" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start="ankle"/></ScalarVariable>
    <ScalarVariable name="stop_on_fall" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="input.cop" valueReference="100" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="input.push" valueReference="103" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="input.anchor" valueReference="104" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="com.x" valueReference="200" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.xd" valueReference="201" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.z" valueReference="202" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.zd" valueReference="203" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="zmp" valueReference="204" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="cp" valueReference="205" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="cmp" valueReference="206" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="applied.cop" valueReference="209" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="state.com.x" valueReference="300" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="state.com.xd" valueReference="301" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="recovered" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="fallen" valueReference="2" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
