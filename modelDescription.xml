<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="WalkingEngine" guid="{d9478415-b875-8a85-b3ad-8a9502090872}" description="Hierarchical walking engine: state machine, footstep planner, Eq. 3 ZMP reference, preview control, swing feet, IK, ankle/hip/step push recovery; simulates one of the six balance models per axis or drives an external plant (plant.* in, cmd.* out)" version="0.1.0" license="MIT OR Apache-2.0" generationTool="ipm 0.1.0" generationDateAndTime="2026-12-13T00:00:00Z" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="WalkingEngine" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="model events: fall, recovery, termination requests (off unless loggingOn)"/>
    <Category name="logStatusWarning" description="messages of calls that return fmi2Warning (on by default)"/>
    <Category name="logStatusError" description="messages of calls that return fmi2Error (always delivered)"/>
    <Category name="logStatusFatal" description="messages of calls that return fmi2Fatal (always delivered)"/>
    <Category name="logAll" description="every message, including a trace of the lifecycle calls (off unless loggingOn)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="robot.m_c" valueReference="0" description="upper-body (main) mass m_c (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" max="10000" start="7"/>
    </ScalarVariable>
    <ScalarVariable name="robot.m_thigh" valueReference="1" description="thigh mass m_1 of each leg (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" max="10000" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="robot.m_shin" valueReference="2" description="shin mass m_2 of each leg (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" max="10000" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="robot.m_foot" valueReference="3" description="foot mass m_3 of each leg (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" max="10000" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="robot.lump_legs" valueReference="4" description="1: the lumped mass m of IP, LIPM and LIPPFM (and the flywheel terms) is m_c plus one leg (10.5 kg by default); 0: m_c alone (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="robot.zc" valueReference="5" description="height Z_c of the (main) COM above the ground (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.45"/>
    </ScalarVariable>
    <ScalarVariable name="robot.z_min" valueReference="6" description="lowest COM height the height strategy may reach (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.4"/>
    </ScalarVariable>
    <ScalarVariable name="robot.z_max" valueReference="7" description="highest COM height the height strategy may reach (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="robot.l0" valueReference="8" description="pendulum length L_0 (Table 1): the IP&apos;s length and the Enhanced LIPPFM&apos;s ankle-to-flywheel distance L" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="robot.l_thigh" valueReference="9" description="thigh length L_1 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.28"/>
    </ScalarVariable>
    <ScalarVariable name="robot.l_shin" valueReference="10" description="shin length L_2 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.28"/>
    </ScalarVariable>
    <ScalarVariable name="robot.foot_length" valueReference="11" description="foot length delta (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="robot.ankle_from_heel" valueReference="12" description="heel-to-ankle distance; the CoP range is [-ankle_from_heel, foot_length - ankle_from_heel] (not in the paper: ankle mid-foot)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="robot.foot_width" valueReference="13" description="foot width for lateral motion (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.06"/>
    </ScalarVariable>
    <ScalarVariable name="robot.flywheel_inertia" valueReference="14" description="flywheel (torso) inertia I_w about its centre: a 7 kg, 0.37 m torso as a rod, m h^2/12 (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1000" start="0.08"/>
    </ScalarVariable>
    <ScalarVariable name="robot.pendulum_com" valueReference="15" description="Enhanced LIPPFM: ankle-to-pendulum-COM distance l; the pendulum is the stance leg (not in the paper: L_0/2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.25"/>
    </ScalarVariable>
    <ScalarVariable name="robot.pendulum_inertia" valueReference="16" description="Enhanced LIPPFM: pendulum inertia I_p about the ankle; a uniform 3.5 kg, 0.5 m rod about its end, m L_0^2/3 (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1000" start="0.2916666666666667"/>
    </ScalarVariable>
    <ScalarVariable name="robot.swing_lift" valueReference="17" description="TMIPM/MMIPM: swing-ankle height above the ground, held during single support (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" max="10" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="robot.swing_foot_x" valueReference="18" description="TMIPM/MMIPM: swing-ankle x relative to the hip, held during single support; the hip sits at the main mass (not in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="robot.g" valueReference="19" description="gravitational acceleration" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0" max="100" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="limits.tau_max" valueReference="20" description="flywheel (hip) torque limit, |tau_w| &lt;= tau_max (Table 1, printed N/m)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="10000" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="limits.theta_max" valueReference="21" description="flywheel (hip) angle limit, |theta_w| &lt;= theta_max (not in the paper: about 34 deg of hip pitch)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0" max="3.1" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="limits.zdd_max" valueReference="22" description="vertical COM acceleration budget, |zdd| &lt;= zdd_max (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0" max="100" start="0.07"/>
    </ScalarVariable>
    <ScalarVariable name="control.k_dcm" valueReference="23" description="capture-point feedback gain k: desired CMP = xi + k (xi - xi_ref)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0" max="1000" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="control.return_omega" valueReference="24" description="natural frequency of the critically damped flywheel return to zero after recovery" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" max="1000" start="3"/>
    </ScalarVariable>
    <ScalarVariable name="control.rest_tol" valueReference="25" description="rest tolerance: |xdot|, |zdot| (m/s) and |theta_w_dot| (rad/s) at or below it count as at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="0" max="1" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="sim.dt" valueReference="26" description="internal fixed RK4 step (1 kHz)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.000001" max="0.1" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="sim.horizon" valueReference="27" description="study run horizon: not recovered by then counts as not recovered" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" max="10000" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="walk.t_ss" valueReference="50" description="default single-support duration T_ss" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="walk.t_ds" valueReference="51" description="default double-support duration T_ds" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="walk.t_init" valueReference="52" description="Initialize duration (COM onto the first support foot)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="walk.step_height" valueReference="53" description="peak swing-foot height" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.03"/>
    </ScalarVariable>
    <ScalarVariable name="walk.foot_separation" valueReference="54" description="nominal lateral distance between the ankles" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="walk.hip_offset" valueReference="55" description="lateral offset of each hip joint from the pelvis centre" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="limits.max_step_x" valueReference="56" description="largest commanded |L_sx|" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="limits.max_step_y" valueReference="57" description="largest commanded |L_sy|" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.03"/>
    </ScalarVariable>
    <ScalarVariable name="limits.min_foot_distance" valueReference="58" description="smallest lateral distance between consecutive footholds" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.07"/>
    </ScalarVariable>
    <ScalarVariable name="limits.max_foot_distance" valueReference="59" description="largest lateral distance between consecutive footholds" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="limits.max_recovery_x" valueReference="60" description="largest forward/backward reach of a recovery step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.16"/>
    </ScalarVariable>
    <ScalarVariable name="limits.t_ss_min" valueReference="61" description="shortest single support" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="limits.t_ss_max" valueReference="62" description="longest single support" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="limits.t_ds_min" valueReference="63" description="shortest double support" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="limits.t_ds_max" valueReference="64" description="longest double support" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="preview.dt" valueReference="65" description="preview-control step (a multiple of sim.dt)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="preview.horizon" valueReference="66" description="preview horizon (&gt;= 1 s)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="preview.q_e" valueReference="67" description="preview weight on the ZMP error" causality="parameter" variability="fixed" initial="exact">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="preview.r" valueReference="68" description="preview weight on the jerk increment" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.000001"/>
    </ScalarVariable>
    <ScalarVariable name="recovery.step_threshold" valueReference="69" description="predicted touch-down capture-point error that triggers a recovery step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="recovery.min_retarget_time" valueReference="70" description="no re-aiming with less single support left" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="recovery.fall_distance" valueReference="71" description="fallen when the COM is this far outside the support polygon" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.15"/>
    </ScalarVariable>
    <ScalarVariable name="estimator.accel_noise" valueReference="72" description="IMU acceleration noise (standard deviation)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="estimator.encoder_noise" valueReference="73" description="joint-encoder noise (standard deviation)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0002"/>
    </ScalarVariable>
    <ScalarVariable name="ik.knee_max" valueReference="74" description="largest knee flexion" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="2.5"/>
    </ScalarVariable>
    <ScalarVariable name="ik.roll_max" valueReference="75" description="largest |hip roll|" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="estimator.seed" valueReference="0" description="seed of the sensor noise" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2147483647" start="305419896"/>
    </ScalarVariable>
    <ScalarVariable name="engine.model" valueReference="0" description="robot model of the controller and of the simulated plant: ip, lipm, tmipm, mmipm, lippfm, elippfm" causality="parameter" variability="fixed" initial="exact">
      <String start="lippfm"/>
    </ScalarVariable>
    <ScalarVariable name="engine.recovery" valueReference="1" description="recovery strategies: ankle, hip, step or a + combination, or none" causality="parameter" variability="fixed" initial="exact">
      <String start="ankle+hip+step"/>
    </ScalarVariable>
    <ScalarVariable name="engine.plant" valueReference="2" description="internal: the engine simulates the model; external: plant.* in, cmd.* out" causality="parameter" variability="fixed" initial="exact">
      <String start="internal"/>
    </ScalarVariable>
    <ScalarVariable name="estimator.enabled" valueReference="0" description="the controller sees the estimated COM (simulated IMU + encoders) instead of the true one" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="stop_on_fall" valueReference="1" description="true: a fall ends the simulation (doStep returns fmi2Discard, terminated)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="command.vx" valueReference="100" description="commanded forward velocity (L_sx = vx (T_ss + T_ds))" causality="input" variability="discrete">
      <Real unit="m/s" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="command.vy" valueReference="101" description="commanded leftward velocity (L_sy = vy (T_ss + T_ds))" causality="input" variability="discrete">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="command.t_ss" valueReference="102" description="commanded single-support duration" causality="input" variability="discrete">
      <Real unit="s" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="command.t_ds" valueReference="103" description="commanded double-support duration" causality="input" variability="discrete">
      <Real unit="s" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="push.fx" valueReference="104" description="push force on the COM, x (forward)" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="push.fy" valueReference="105" description="push force on the COM, y (left)" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.x" valueReference="130" description="external plant COM x, world frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.y" valueReference="131" description="external plant COM y, world frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.xd" valueReference="132" description="external plant COM x velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.yd" valueReference="133" description="external plant COM y velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.z" valueReference="134" description="external plant COM height" causality="input" variability="continuous">
      <Real unit="m" start="0.45"/>
    </ScalarVariable>
    <ScalarVariable name="plant.zd" valueReference="135" description="external plant COM vertical velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.theta_x" valueReference="136" description="external plant flywheel angle (torso pitch)" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.theta_y" valueReference="137" description="external plant flywheel angle (hip roll)" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.theta_d_x" valueReference="138" description="external plant flywheel rate (torso pitch)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plant.theta_d_y" valueReference="139" description="external plant flywheel rate (hip roll)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="command.start" valueReference="10" description="start walking on a rising edge (true at initialisation counts as one: by default the engine starts walking)" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="command.stop" valueReference="11" description="stop walking (closing step, then Idle) on a rising edge" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="com.x" valueReference="200" description="true COM x, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="com.y" valueReference="201" description="true COM y, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="com.z" valueReference="202" description="true COM z, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="com.vx" valueReference="203" description="true COM velocity x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="com.vy" valueReference="204" description="true COM velocity y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="com.vz" valueReference="205" description="true COM velocity z" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="com_ref.x" valueReference="206" description="reference COM x (preview cart-table)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp_ref.x" valueReference="207" description="reference ZMP x (Eq. 3)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp_preview.x" valueReference="208" description="preview cart-table ZMP x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp.x" valueReference="209" description="actual ZMP x (CoP applied)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cp.x" valueReference="210" description="capture point x of the true state" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cp_ref.x" valueReference="211" description="reference capture point x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="com_ref.y" valueReference="212" description="reference COM y (preview cart-table)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp_ref.y" valueReference="213" description="reference ZMP y (Eq. 3)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp_preview.y" valueReference="214" description="preview cart-table ZMP y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="zmp.y" valueReference="215" description="actual ZMP y (CoP applied)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cp.y" valueReference="216" description="capture point y of the true state" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cp_ref.y" valueReference="217" description="reference capture point y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.left.x" valueReference="218" description="left ankle x, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.left.y" valueReference="219" description="left ankle y, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.left.z" valueReference="220" description="left ankle z, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.right.x" valueReference="221" description="right ankle x, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.right.y" valueReference="222" description="right ankle y, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="foot.right.z" valueReference="223" description="right ankle z, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="swing.x" valueReference="224" description="swing ankle x (last swing foot when not swinging)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="swing.y" valueReference="225" description="swing ankle y (last swing foot when not swinging)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="swing.z" valueReference="226" description="swing ankle z (last swing foot when not swinging)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.cop.x" valueReference="227" description="CoP to apply, x, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.tau.x" valueReference="228" description="flywheel torque to apply about the x axis model" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.anchor.x" valueReference="229" description="plant pivot (stance ankle) x" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.cop.y" valueReference="230" description="CoP to apply, y, world frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.tau.y" valueReference="231" description="flywheel torque to apply about the y axis model" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="cmd.anchor.y" valueReference="232" description="plant pivot (stance ankle) y" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="joint.left.hip_roll" valueReference="233" description="commanded left hip_roll angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.left.hip_pitch" valueReference="234" description="commanded left hip_pitch angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.left.knee" valueReference="235" description="commanded left knee angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.left.ankle_pitch" valueReference="236" description="commanded left ankle_pitch angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.left.ankle_roll" valueReference="237" description="commanded left ankle_roll angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.right.hip_roll" valueReference="238" description="commanded right hip_roll angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.right.hip_pitch" valueReference="239" description="commanded right hip_pitch angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.right.knee" valueReference="240" description="commanded right knee angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.right.ankle_pitch" valueReference="241" description="commanded right ankle_pitch angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="joint.right.ankle_roll" valueReference="242" description="commanded right ankle_roll angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="plan.next.x" valueReference="243" description="the next planned foothold, x, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="plan.next.y" valueReference="244" description="the next planned foothold, y, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="plan.second.x" valueReference="245" description="the second planned foothold, x, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="plan.second.y" valueReference="246" description="the second planned foothold, y, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="plan.third.x" valueReference="247" description="the third planned foothold, x, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="plan.third.y" valueReference="248" description="the third planned foothold, y, world frame (next: where the swing foot lands; past the plan&apos;s end the last one repeats)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="state.code" valueReference="10" description="state: 0 idle, 1 initialize, 2 single support, 3 double support" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="strategy.code" valueReference="11" description="strategy in use: 0 none, 1 ankle, 2 hip, 3 step" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="clamp.count" valueReference="12" description="commands or plans changed by a limit so far" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="strategy.events" valueReference="13" description="strategy changes so far" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="steps.done" valueReference="14" description="steps completed" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="state" valueReference="10" description="state-machine state name" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
    <ScalarVariable name="strategy" valueReference="11" description="strategy in use: none, ankle, hip, step" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
    <ScalarVariable name="fallen" valueReference="20" description="the robot has fallen (latched)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="swinging" valueReference="21" description="a foot is swinging" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="ik.left.reachable" valueReference="22" description="the left foot target was reachable" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="ik.right.reachable" valueReference="23" description="the right foot target was reachable" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="telemetry.enabled" valueReference="900" description="true: stream every Real output over Zenoh at the start and after every step (off by default; never fails or blocks a step, samples that cannot be sent are counted and reported at fmi2Terminate)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="telemetry.endpoint" valueReference="900" description="Zenoh endpoint to connect to, tcp/HOST:PORT (the default is where `ipm record` listens)" causality="parameter" variability="fixed" initial="exact">
      <String start="tcp/127.0.0.1:7447"/>
    </ScalarVariable>
    <ScalarVariable name="telemetry.run" valueReference="901" description="run id of the key ipm/&lt;run&gt;/&lt;unit&gt;/...: non-empty, none of / * $ ? # or spaces" causality="parameter" variability="fixed" initial="exact">
      <String start="fmu"/>
    </ScalarVariable>
    <ScalarVariable name="telemetry.unit" valueReference="902" description="unit name of the key ipm/&lt;run&gt;/&lt;unit&gt;/...; empty: the FMI instance name (characters a key cannot hold become _)" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="telemetry.wait" valueReference="900" description="at fmi2ExitInitializationMode, wait up to this long for a recorder to subscribe (so the first samples are not lost); streaming starts anyway" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" max="60" start="2"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="79" dependencies=""/>
      <Unknown index="80" dependencies=""/>
      <Unknown index="81" dependencies=""/>
      <Unknown index="82" dependencies=""/>
      <Unknown index="83" dependencies=""/>
      <Unknown index="84" dependencies=""/>
      <Unknown index="85" dependencies=""/>
      <Unknown index="86" dependencies=""/>
      <Unknown index="87" dependencies=""/>
      <Unknown index="88" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="89" dependencies=""/>
      <Unknown index="90" dependencies=""/>
      <Unknown index="91" dependencies=""/>
      <Unknown index="92" dependencies=""/>
      <Unknown index="93" dependencies=""/>
      <Unknown index="94" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="95" dependencies=""/>
      <Unknown index="96" dependencies=""/>
      <Unknown index="97" dependencies=""/>
      <Unknown index="98" dependencies=""/>
      <Unknown index="99" dependencies=""/>
      <Unknown index="100" dependencies=""/>
      <Unknown index="101" dependencies=""/>
      <Unknown index="102" dependencies=""/>
      <Unknown index="103" dependencies=""/>
      <Unknown index="104" dependencies=""/>
      <Unknown index="105" dependencies=""/>
      <Unknown index="106" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="107" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="108" dependencies=""/>
      <Unknown index="109" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="110" dependencies="67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="111" dependencies=""/>
      <Unknown index="112" dependencies=""/>
      <Unknown index="113" dependencies=""/>
      <Unknown index="114" dependencies=""/>
      <Unknown index="115" dependencies=""/>
      <Unknown index="116" dependencies=""/>
      <Unknown index="117" dependencies=""/>
      <Unknown index="118" dependencies=""/>
      <Unknown index="119" dependencies=""/>
      <Unknown index="120" dependencies=""/>
      <Unknown index="121" dependencies=""/>
      <Unknown index="122" dependencies=""/>
      <Unknown index="123" dependencies=""/>
      <Unknown index="124" dependencies=""/>
      <Unknown index="125" dependencies=""/>
      <Unknown index="126" dependencies=""/>
      <Unknown index="127" dependencies=""/>
      <Unknown index="128" dependencies=""/>
      <Unknown index="129" dependencies=""/>
      <Unknown index="130" dependencies=""/>
      <Unknown index="131" dependencies=""/>
      <Unknown index="132" dependencies=""/>
      <Unknown index="133" dependencies=""/>
      <Unknown index="134" dependencies=""/>
      <Unknown index="135" dependencies=""/>
      <Unknown index="136" dependencies=""/>
      <Unknown index="137" dependencies=""/>
      <Unknown index="138" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="89"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="94"/>
      <Unknown index="95"/>
      <Unknown index="96"/>
      <Unknown index="97"/>
      <Unknown index="98"/>
      <Unknown index="99"/>
      <Unknown index="100"/>
      <Unknown index="101"/>
      <Unknown index="102"/>
      <Unknown index="103"/>
      <Unknown index="104"/>
      <Unknown index="105"/>
      <Unknown index="106"/>
      <Unknown index="107"/>
      <Unknown index="108"/>
      <Unknown index="109"/>
      <Unknown index="110"/>
      <Unknown index="111"/>
      <Unknown index="112"/>
      <Unknown index="113"/>
      <Unknown index="114"/>
      <Unknown index="115"/>
      <Unknown index="116"/>
      <Unknown index="117"/>
      <Unknown index="118"/>
      <Unknown index="119"/>
      <Unknown index="120"/>
      <Unknown index="121"/>
      <Unknown index="122"/>
      <Unknown index="123"/>
      <Unknown index="124"/>
      <Unknown index="125"/>
      <Unknown index="126"/>
      <Unknown index="127"/>
      <Unknown index="128"/>
      <Unknown index="129"/>
      <Unknown index="130"/>
      <Unknown index="131"/>
      <Unknown index="132"/>
      <Unknown index="133"/>
      <Unknown index="134"/>
      <Unknown index="135"/>
      <Unknown index="136"/>
      <Unknown index="137"/>
      <Unknown index="138"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
