<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="QuarterCar"
  instantiationToken="{6f0b7d2e-1c4a-4a8e-9a51-7a3c2d9e0b13}"
  description="Nonlinear quarter car (wheel and body masses, cubic spring, asymmetric damper, polynomial tire) with service-life degradation factors k1..k3 and optional strut friction, bump stop, tire lift-off, tire damping and payload"
  author="the qcar developers"
  generationTool="qcar 0.1.0"
  version="0.1.0"
  copyright="Copyright (c) 2026 the qcar developers"
  license="MIT OR Apache-2.0"
  variableNamingConvention="flat">
  <ModelExchange
    modelIdentifier="QuarterCar"
    needsCompletedIntegratorStep="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"/>
  <CoSimulation
    modelIdentifier="QuarterCar"
    canHandleVariableCommunicationStepSize="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    canReturnEarlyAfterIntermediateUpdate="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="mm/s" factor="1000"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
      <DisplayUnit name="g" factor="0.10197162129779283"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
      <DisplayUnit name="N/mm" factor="0.001"/>
    </Unit>
    <Unit name="N/m2">
      <BaseUnit kg="1" m="-1" s="-2"/>
    </Unit>
    <Unit name="N/m3">
      <BaseUnit kg="1" m="-2" s="-2"/>
    </Unit>
    <Unit name="N/s">
      <BaseUnit kg="1" m="1" s="-3"/>
    </Unit>
    <Unit name="N.s3/m3">
      <BaseUnit kg="1" m="-2" s="1"/>
    </Unit>
    <Unit name="N.s/m2">
      <BaseUnit kg="1" m="-1" s="-1"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="N.s2/m2">
      <BaseUnit kg="1" m="-1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Initialization, steps, state changes and parameter changes"/>
    <Category name="logStatusWarning" description="Calls that return fmi3Warning"/>
    <Category name="logStatusDiscard" description="Calls that return fmi3Discard"/>
    <Category name="logStatusError" description="Calls that return fmi3Error"/>
    <Category name="logStatusFatal" description="Calls that return fmi3Fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10.24" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="body_accel" valueReference="1" description="Body (sprung mass) vertical acceleration z2'', gravity removed, up positive" causality="output" variability="continuous" initial="calculated" unit="m/s2" displayUnit="g"/>
    <Float64 name="wheel_accel" valueReference="2" description="Wheel (unsprung mass) vertical acceleration z1'', gravity removed, up positive" causality="output" variability="continuous" initial="calculated" unit="m/s2" displayUnit="g"/>
    <Float64 name="body_pos" valueReference="3" description="Body displacement z2 from the static equilibrium, up positive (state)" causality="output" variability="continuous" initial="calculated" unit="m" displayUnit="mm"/>
    <Float64 name="wheel_pos" valueReference="4" description="Wheel displacement z1 from the static equilibrium, up positive (state)" causality="output" variability="continuous" initial="calculated" unit="m" displayUnit="mm"/>
    <Float64 name="body_vel" valueReference="5" description="Body vertical velocity v2, up positive (state)" causality="output" variability="continuous" initial="calculated" unit="m/s"/>
    <Float64 name="wheel_vel" valueReference="6" description="Wheel vertical velocity v1, up positive (state)" causality="output" variability="continuous" initial="calculated" unit="m/s"/>
    <Float64 name="susp_travel" valueReference="7" description="Suspension travel z2 - z1, positive in rebound" causality="output" variability="continuous" initial="calculated" unit="m" displayUnit="mm"/>
    <Float64 name="tire_compression" valueReference="8" description="Total tire compression D = D0 + q - z1, &gt; 0 in contact" causality="output" variability="continuous" initial="calculated" unit="m" displayUnit="mm"/>
    <Float64 name="spring_force" valueReference="9" description="Spring force Fs = k1*(c1*s + c2*s^3), compression positive" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="damper_force" valueReference="10" description="Damper force Fd (eq. 5 with k2), compression positive" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="tire_force" valueReference="11" description="Total tire force Ftire (eq. 6 with k3, tire damping, lift-off clamp)" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="susp_force" valueReference="12" description="Total suspension force Fs + Fd + Ff + Fb + Fa + Fc (Fc: the correction terms), pushing body and wheel apart" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="actuator_applied_force" valueReference="13" description="Applied actuator force Fa (state of the actuator lag: lag*Fa' = gain*actuator_force - Fa; equal to gain*actuator_force and unused while actuator.lag = 0)" causality="local" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="top_mount_deflection" valueReference="14" description="Compression of the damper's top mount (state; unused while top_mount.stiffness = 0, a rigid mount)" causality="local" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="road_height" valueReference="20" description="Road height q under the tire, up positive" causality="input" variability="continuous" unit="m" min="-1000" max="1000" start="0"/>
    <Float64 name="road_velocity" valueReference="21" description="Road vertical velocity dq/dt (feeds tire damping only)" causality="input" variability="continuous" unit="m/s" min="-1000" max="1000" start="0"/>
    <Float64 name="actuator_force" valueReference="22" description="Active-suspension force between body and wheel, positive pushing them apart" causality="input" variability="continuous" unit="N" min="-1000000" max="1000000" start="0"/>
    <Float64 name="der(wheel_pos)" valueReference="30" description="Derivative of wheel_pos" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="4"/>
    <Float64 name="der(wheel_vel)" valueReference="31" description="Derivative of wheel_vel" causality="local" variability="continuous" initial="calculated" unit="m/s2" derivative="6"/>
    <Float64 name="der(body_pos)" valueReference="32" description="Derivative of body_pos" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="3"/>
    <Float64 name="der(body_vel)" valueReference="33" description="Derivative of body_vel" causality="local" variability="continuous" initial="calculated" unit="m/s2" derivative="5"/>
    <Float64 name="der(actuator_applied_force)" valueReference="34" description="Derivative of actuator_applied_force (0 while actuator.lag = 0)" causality="local" variability="continuous" initial="calculated" unit="N/s" derivative="13"/>
    <Float64 name="der(top_mount_deflection)" valueReference="35" description="Derivative of top_mount_deflection (0 while top_mount.stiffness = 0)" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="14"/>
    <Float64 name="m1" valueReference="100" description="Unsprung mass (wheel, quarter car)" causality="parameter" variability="fixed" unit="kg" min="0.01" start="27.5"/>
    <Float64 name="m2" valueReference="101" description="Sprung mass (body, quarter car), without payload" causality="parameter" variability="fixed" unit="kg" min="0.01" start="250"/>
    <Float64 name="spring.c1" valueReference="102" description="Spring linear stiffness (eq. 4)" causality="parameter" variability="tunable" unit="N/m" start="50000"/>
    <Float64 name="spring.c2" valueReference="103" description="Spring cubic stiffness (eq. 4)" causality="parameter" variability="tunable" unit="N/m3" start="10000"/>
    <Float64 name="tire.c3" valueReference="104" description="Tire linear radial stiffness (eq. 6)" causality="parameter" variability="tunable" unit="N/m" start="150000"/>
    <Float64 name="tire.c4" valueReference="105" description="Tire quadratic radial stiffness (eq. 6)" causality="parameter" variability="tunable" unit="N/m2" start="1000000"/>
    <Float64 name="tire.c5" valueReference="106" description="Tire cubic radial stiffness (eq. 6)" causality="parameter" variability="tunable" unit="N/m3" start="0"/>
    <Float64 name="damper.x1" valueReference="107" description="Damper constant force term (eq. 5)" causality="parameter" variability="tunable" unit="N" start="0"/>
    <Float64 name="damper.x2" valueReference="108" description="Damper linear coefficient in compression (eq. 5)" causality="parameter" variability="tunable" unit="N.s/m" start="1200"/>
    <Float64 name="damper.x3" valueReference="109" description="Damper linear coefficient in rebound (eq. 5)" causality="parameter" variability="tunable" unit="N.s/m" start="3000"/>
    <Float64 name="damper.x4" valueReference="110" description="Damper quadratic coefficient, times sdot*|sdot| (eq. 5)" causality="parameter" variability="tunable" unit="N.s2/m2" start="-300"/>
    <Float64 name="damper.x5" valueReference="111" description="Damper position factor, constant part (eq. 5)" causality="parameter" variability="tunable" start="1"/>
    <Float64 name="damper.x6" valueReference="112" description="Damper position factor, tanh part (eq. 5)" causality="parameter" variability="tunable" start="0.1"/>
    <Float64 name="damper.sigma_dz" valueReference="113" description="Standard deviation of suspension travel scaling the tanh argument (eq. 5)" causality="parameter" variability="tunable" unit="m" min="0.000000001" start="0.01"/>
    <Int32 name="damper.tanh_mode" valueReference="114" description="Damper position shape: 0 exact tanh, 1 the paper's cubic u - u^3/3 (valid for |u| &lt; 1)" causality="parameter" variability="fixed" min="0" max="1" start="0"/>
    <Float64 name="degradation.k1" valueReference="115" description="Spring degradation factor (1 new, 0.95 after 200 000 km)" causality="parameter" variability="tunable" min="0" start="1"/>
    <Float64 name="degradation.k2" valueReference="116" description="Damper degradation factor (1 new, 0.83 after 200 000 km)" causality="parameter" variability="tunable" min="0" start="1"/>
    <Float64 name="degradation.k3" valueReference="117" description="Tire degradation factor (1 new, 0.70 after 200 000 km)" causality="parameter" variability="tunable" min="0" start="1"/>
    <Float64 name="gravity" valueReference="118" description="Gravitational acceleration" causality="parameter" variability="fixed" unit="m/s2" min="0.000000001" start="9.81"/>
    <Float64 name="solver.step" valueReference="119" description="Largest RK4 substep inside a communication step" causality="parameter" variability="fixed" unit="s" min="0.000001" start="0.001"/>
    <Float64 name="friction.force" valueReference="120" description="Strut dry friction force Fc (smoothed by tanh(sdot/v_eps))" causality="parameter" variability="tunable" unit="N" min="0" start="0"/>
    <Float64 name="friction.v_eps" valueReference="121" description="Strut friction smoothing velocity" causality="parameter" variability="tunable" unit="m/s" min="0.000000001" start="0.005"/>
    <Float64 name="bump_stop.gap" valueReference="122" description="Free compression travel from the static equilibrium before the bump stop" causality="parameter" variability="tunable" unit="m" min="0" start="0.05"/>
    <Float64 name="bump_stop.stiffness" valueReference="123" description="Bump stop stiffness kb" causality="parameter" variability="tunable" unit="N/m" min="0" start="0"/>
    <Boolean name="tire.lift_off" valueReference="124" description="Clamp the total tire force to &gt;= 0 so the wheel can leave the road" causality="parameter" variability="tunable" start="false"/>
    <Float64 name="tire.damping" valueReference="125" description="Tire damping coefficient ct" causality="parameter" variability="tunable" unit="N.s/m" min="0" start="0"/>
    <Float64 name="payload.mass" valueReference="126" description="Payload (passengers, luggage) added to the sprung mass; negative for a body lighter than m2, down to -0.5*m2" causality="parameter" variability="tunable" unit="kg" start="0"/>
    <Float64 name="actuator.gain" valueReference="127" description="Actuator gain: the applied force follows actuator.gain * actuator_force (either sign)" causality="parameter" variability="tunable" min="-1000" max="1000" start="1"/>
    <Float64 name="actuator.lag" valueReference="128" description="Actuator first-order lag time constant (0: the force is applied at once)" causality="parameter" variability="tunable" unit="s" min="0" start="0"/>
    <Float64 name="top_mount.stiffness" valueReference="129" description="Compliant damper top mount: series stiffness between damper and body (0: rigid)" causality="parameter" variability="tunable" unit="N/m" min="0" start="0"/>
    <Float64 name="top_mount.damping" valueReference="130" description="Compliant damper top mount: series damping between damper and body (with top_mount.stiffness &gt; 0)" causality="parameter" variability="tunable" unit="N.s/m" min="0" start="0"/>
    <Float64 name="correction.susp_d2" valueReference="131" description="Generic suspension-force correction: coefficient of d^2 (d = z1 - z2)" causality="parameter" variability="tunable" unit="N/m2" start="0"/>
    <Float64 name="correction.susp_d3" valueReference="132" description="Generic suspension-force correction: coefficient of d^3" causality="parameter" variability="tunable" unit="N/m3" start="0"/>
    <Float64 name="correction.susp_v2" valueReference="133" description="Generic suspension-force correction: coefficient of sdot*|sdot|" causality="parameter" variability="tunable" unit="N.s2/m2" start="0"/>
    <Float64 name="correction.susp_v3" valueReference="134" description="Generic suspension-force correction: coefficient of sdot^3" causality="parameter" variability="tunable" unit="N.s3/m3" start="0"/>
    <Float64 name="correction.susp_dv" valueReference="135" description="Generic suspension-force correction: coefficient of d*sdot" causality="parameter" variability="tunable" unit="N.s/m2" start="0"/>
    <Float64 name="correction.tire_d2" valueReference="136" description="Generic tire-force correction: coefficient of (q - z1)^2" causality="parameter" variability="tunable" unit="N/m2" start="0"/>
    <Float64 name="correction.tire_d3" valueReference="137" description="Generic tire-force correction: coefficient of (q - z1)^3" causality="parameter" variability="tunable" unit="N/m3" start="0"/>
    <Float64 name="correction.susp_vc" valueReference="138" description="Generic suspension-force correction: coefficient of max(sdot, 0), the compression side's slope" causality="parameter" variability="tunable" unit="N.s/m" start="0"/>
    <Float64 name="correction.susp_kc" valueReference="139" description="Generic suspension-force correction: coefficient of tanh(max(sdot, 0) / 0.1 m/s), a compression-side valve knee" causality="parameter" variability="tunable" unit="N" start="0"/>
    <Float64 name="correction.susp_kr" valueReference="140" description="Generic suspension-force correction: coefficient of tanh(min(sdot, 0) / 0.1 m/s), a rebound-side valve knee" causality="parameter" variability="tunable" unit="N" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <ContinuousStateDerivative valueReference="30"/>
    <ContinuousStateDerivative valueReference="31"/>
    <ContinuousStateDerivative valueReference="32"/>
    <ContinuousStateDerivative valueReference="33"/>
    <ContinuousStateDerivative valueReference="34"/>
    <ContinuousStateDerivative valueReference="35"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
    <InitialUnknown valueReference="34"/>
    <InitialUnknown valueReference="35"/>
  </ModelStructure>
</fmiModelDescription>
