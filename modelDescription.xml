<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearPair" guid="{1430b4f6-95d2-9811-0496-0e3fd03aba72}" description="Torsional spur gear pair with time-varying mesh stiffness, backlash and mesh damping (gearphase 0.1.0); optional half-pitch phasing gear" generationTool="gearphase" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="GearPair" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="um" factor="1000000.0"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="deg">
      <BaseUnit rad="1" factor="0.017453292519943295"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors: bad calls, bad values, divergence"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logEvents" description="Life-cycle events: initialization, reset, state restore"/>
    <Category name="logCalls" description="Every call, when debug logging is on"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="0.1" stepSize="1e-4"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="input_speed" valueReference="1" causality="input" variability="continuous" description="Input (pinion) speed; the mesh phase integrates it">
      <Real unit="rad/s" displayUnit="rpm" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="input_torque" valueReference="2" causality="input" variability="continuous" description="Input torque Ti on the pinion">
      <Real unit="N.m" min="-1000000000.0" max="1000000000.0" start="150.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="load_torque" valueReference="3" causality="input" variability="continuous" description="Load torque To on gear 2 (the paper: (r2/r1) Ti)">
      <Real unit="N.m" min="-1000000000.0" max="1000000000.0" start="150.0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="dte" valueReference="10" causality="output" variability="continuous" initial="calculated" description="Dynamic transmission error x = r1 theta1 - r2 theta2 (includes the backlash offset b)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="dte_velocity" valueReference="11" causality="output" variability="continuous" initial="calculated" description="Rate of the DTE">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="mesh_force" valueReference="12" causality="output" variability="continuous" initial="calculated" description="Mesh force k(t) beta(x) + c x'">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="mesh_stiffness" valueReference="13" causality="output" variability="continuous" initial="calculated" description="Mesh stiffness k(t)">
      <Real unit="N/m"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="contact_state" valueReference="14" causality="output" variability="discrete" initial="calculated" description="1 drive-side contact, 0 separated, -1 back-side contact">
      <Integer min="-1" max="1"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="theta1" valueReference="15" causality="output" variability="continuous" initial="calculated" description="Pinion vibration angle about rigid rotation">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="theta2" valueReference="16" causality="output" variability="continuous" initial="calculated" description="Gear 2 vibration angle about rigid rotation">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="omega1" valueReference="17" causality="output" variability="continuous" initial="calculated" description="Pinion vibration rate about rigid rotation">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="omega2" valueReference="18" causality="output" variability="continuous" initial="calculated" description="Gear 2 vibration rate about rigid rotation">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="mesh_phase" valueReference="19" causality="output" variability="continuous" initial="calculated" description="Fractional mesh phase, mesh cycles">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="phasing" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="Half-pitch phasing gear (two half-width pairs) instead of the normal gear">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="contact_ratio" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="Contact ratio CR">
      <Real min="1.0" max="2.0" start="1.75"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="mesh_stiffness_mean" valueReference="102" causality="parameter" variability="fixed" initial="exact" description="Mean mesh stiffness k0">
      <Real unit="N/m" min="1.0" max="10000000000000.0" start="462100000.0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="damping_ratio" valueReference="103" causality="parameter" variability="fixed" initial="exact" description="Mesh damping ratio zeta (Eq. 5, gear inertias)">
      <Real min="0.0" max="2.0" start="0.07"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="backlash" valueReference="104" causality="parameter" variability="fixed" initial="exact" description="Total backlash 2b">
      <Real unit="m" min="0.0" max="0.1" start="0.0004"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="fourier_terms" valueReference="105" causality="parameter" variability="fixed" initial="exact" description="Fourier terms L of s(t) (Eq. 6); 0 = exact sawtooth">
      <Integer min="0" max="2000" start="30"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="solver_step" valueReference="106" causality="parameter" variability="fixed" initial="exact" description="Internal solver step">
      <Real unit="s" min="1e-9" max="0.01" start="1e-5"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="solver" valueReference="107" causality="parameter" variability="fixed" initial="exact" description="0 = fixed-step RK5 (the paper's), 1 = exact event-driven">
      <Integer min="0" max="1" start="0"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="teeth_pinion" valueReference="108" causality="parameter" variability="fixed" initial="exact" description="Teeth of the pinion (sets the mesh frequency)">
      <Integer min="5" max="1000" start="50"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="teeth_gear" valueReference="109" causality="parameter" variability="fixed" initial="exact" description="Teeth of gear 2">
      <Integer min="5" max="1000" start="50"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="module" valueReference="110" causality="parameter" variability="fixed" initial="exact" description="Module">
      <Real unit="m" min="1e-6" max="1.0" start="0.003"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="pressure_angle" valueReference="111" causality="parameter" variability="fixed" initial="exact" description="Pressure angle">
      <Real unit="deg" min="1.0" max="44.0" start="20.0"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="base_radius_pinion" valueReference="112" causality="parameter" variability="fixed" initial="exact" description="Base radius r1">
      <Real unit="m" min="1e-6" max="100.0" start="0.07047"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="base_radius_gear" valueReference="113" causality="parameter" variability="fixed" initial="exact" description="Base radius r2">
      <Real unit="m" min="1e-6" max="100.0" start="0.07047"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="inertia_pinion" valueReference="114" causality="parameter" variability="fixed" initial="exact" description="Pinion inertia I1">
      <Real unit="kg.m2" min="1e-12" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="inertia_gear" valueReference="115" causality="parameter" variability="fixed" initial="exact" description="Gear 2 inertia I2">
      <Real unit="kg.m2" min="1e-12" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="inertia_driver" valueReference="116" causality="parameter" variability="fixed" initial="exact" description="Driver inertia Ii lumped on the input shaft">
      <Real unit="kg.m2" min="0.0" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="inertia_load" valueReference="117" causality="parameter" variability="fixed" initial="exact" description="Load inertia Io lumped on the output shaft">
      <Real unit="kg.m2" min="0.0" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
