<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearPair" guid="{a74a07b4-654d-463e-3165-730dadaf3b65}" description="Torsional spur gear pair with time-varying mesh stiffness, backlash and mesh damping (gearphase 0.1.0); optional half-pitch phasing gear" generationTool="gearphase" variableNamingConvention="structured" numberOfEventIndicators="0">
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
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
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
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="GearBacklashFrom" description="gear.backlash_from">
      <Enumeration>
        <Item name="given" value="1"/>
        <Item name="geometry" value="2"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="MeshGear" description="mesh.gear">
      <Enumeration>
        <Item name="normal" value="1"/>
        <Item name="phasing" value="2"/>
        <Item name="sub-pairs" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="MeshStiffnessModel" description="mesh.stiffness_model">
      <Enumeration>
        <Item name="rectangular" value="1"/>
        <Item name="iso6336" value="2"/>
        <Item name="tooth-contact" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="MeshDampingBasis" description="mesh.damping_basis">
      <Enumeration>
        <Item name="gear-inertias" value="1"/>
        <Item name="system-inertias" value="2"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="MeshDampingWhen" description="mesh.damping_when">
      <Enumeration>
        <Item name="always" value="1"/>
        <Item name="in-contact" value="2"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="MeshToothStiffnessBasis" description="mesh.tooth_stiffness_basis">
      <Enumeration>
        <Item name="mean-per-sub-pair" value="1"/>
        <Item name="equal-tooth-stiffness" value="2"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="SolverMethod" description="solver.method">
      <Enumeration>
        <Item name="rk5" value="1"/>
        <Item name="reference" value="2"/>
        <Item name="exact" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="TeethReliefShape" description="teeth.relief_shape">
      <Enumeration>
        <Item name="linear" value="1"/>
        <Item name="parabolic" value="2"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="FaultGear" description="fault.gear">
      <Enumeration>
        <Item name="none" value="1"/>
        <Item name="pinion" value="2"/>
        <Item name="gear" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="FaultKind" description="fault.kind">
      <Enumeration>
        <Item name="crack" value="1"/>
        <Item name="spall" value="2"/>
        <Item name="chip" value="3"/>
        <Item name="missing" value="4"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="CouplingMode" description="coupling.mode">
      <Enumeration>
        <Item name="prescribed-speed" value="1"/>
        <Item name="flange" value="2"/>
        <Item name="torque-driven" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="CouplingTorqueExtrapolation" description="coupling.torque_extrapolation">
      <Enumeration>
        <Item name="hold" value="1"/>
        <Item name="linear" value="2"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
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
    <ScalarVariable name="input_torque" valueReference="2" causality="input" variability="continuous" description="Input torque on the pinion (Ti; load.input_torque_n_m)">
      <Real unit="N.m" min="-1000000000.0" max="1000000000.0" start="150.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="load_torque" valueReference="3" causality="input" variability="continuous" description="Load torque on gear 2 (To; the paper: (r2/r1) Ti, the start value); in the flange and torque-driven modes the output flange's torque input">
      <Real unit="N.m" min="-1000000000.0" max="1000000000.0" start="150.0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="input_angle" valueReference="4" causality="input" variability="continuous" description="Input flange angle from the upstream component (coupling.mode = flange); while never set after initialization the FMU integrates input_speed">
      <Real unit="rad" min="-1000000000000.0" max="1000000000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="dte" valueReference="10" causality="output" variability="continuous" initial="calculated" description="Dynamic transmission error x = r1 theta1 - r2 theta2 (includes the backlash offset b)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="dte_velocity" valueReference="11" causality="output" variability="continuous" initial="calculated" description="Rate of the DTE">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="mesh_force" valueReference="12" causality="output" variability="continuous" initial="calculated" description="Mesh force k(t) beta(x) + c x'">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="mesh_stiffness" valueReference="13" causality="output" variability="continuous" initial="calculated" description="Mesh stiffness k(t)">
      <Real unit="N/m"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="contact_state" valueReference="14" causality="output" variability="discrete" initial="calculated" description="1 drive-side contact, 0 separated, -1 back-side contact">
      <Integer min="-1" max="1"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="theta1" valueReference="15" causality="output" variability="continuous" initial="calculated" description="Pinion vibration angle about rigid rotation">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="theta2" valueReference="16" causality="output" variability="continuous" initial="calculated" description="Gear 2 vibration angle about rigid rotation">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="omega1" valueReference="17" causality="output" variability="continuous" initial="calculated" description="Pinion vibration rate about rigid rotation">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="omega2" valueReference="18" causality="output" variability="continuous" initial="calculated" description="Gear 2 vibration rate about rigid rotation">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="mesh_phase" valueReference="19" causality="output" variability="continuous" initial="calculated" description="Fractional mesh phase, mesh cycles">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="input_shaft_angle" valueReference="20" causality="output" variability="continuous" initial="calculated" description="Total angle of the input shaft (the pinion)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="input_shaft_speed" valueReference="21" causality="output" variability="continuous" initial="calculated" description="Total speed of the input shaft (the pinion)">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="output_angle" valueReference="22" causality="output" variability="continuous" initial="calculated" description="Total angle of the output shaft (gear 2): the output flange">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="output_speed" valueReference="23" causality="output" variability="continuous" initial="calculated" description="Total speed of the output shaft (gear 2): the output flange">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="input_flange_torque" valueReference="24" causality="output" variability="continuous" initial="calculated" description="Torque delivered into the stage at its input flange: input_torque (prescribed-speed, torque-driven) or the input shaft's torque k (input_angle - pinion angle) + c (input_speed - pinion speed) (flange); connect it to the upstream stage's load_torque">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="output_flange_torque" valueReference="25" causality="output" variability="continuous" initial="calculated" description="Torque the stage delivers at its output flange (equal to load_torque, which the neighbour sets)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="gear.teeth_pinion" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="Teeth of the pinion (gear 1); sets the tooth mesh frequency z1 n / 60 (z1)">
      <Integer min="5" max="1000" start="50"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="gear.teeth_gear" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="Teeth of gear 2 (z2)">
      <Integer min="5" max="1000" start="50"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="gear.module_m" valueReference="102" causality="parameter" variability="fixed" initial="exact" description="Module (m)">
      <Real unit="m" min="1e-6" max="1.0" start="0.003"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="gear.pressure_angle_deg" valueReference="103" causality="parameter" variability="fixed" initial="exact" description="Pressure angle (alpha)">
      <Real unit="deg" min="1.0" max="44.0" start="20.0"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="gear.face_width_m" valueReference="104" causality="parameter" variability="fixed" initial="exact" description="Face width of the normal gear (Table 1; the dynamics use it with mesh.stiffness_model = iso6336 or tooth-contact) (w)">
      <Real unit="m" min="1e-6" max="10.0" start="0.02"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="gear.helix_angle_deg" valueReference="105" causality="parameter" variability="fixed" initial="exact" description="Helix angle at the reference circle (0: spur); module and pressure angle are normal (iso6336, tooth-contact) (beta)">
      <Real unit="deg" min="0.0" max="45.0" start="0.0"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="gear.profile_shift_pinion" valueReference="106" causality="parameter" variability="fixed" initial="exact" description="Profile shift coefficient of the pinion (iso6336, tooth-contact) (x1)">
      <Real min="-1.0" max="2.0" start="0.0"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="gear.profile_shift_gear" valueReference="107" causality="parameter" variability="fixed" initial="exact" description="Profile shift coefficient of gear 2 (iso6336, tooth-contact) (x2)">
      <Real min="-1.0" max="2.0" start="0.0"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="gear.addendum_factor" valueReference="108" causality="parameter" variability="fixed" initial="exact" description="Addendum of the basic rack per module: the tip radii (iso6336, tooth-contact) (h_aP*)">
      <Real min="0.5" max="1.5" start="1.0"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="gear.dedendum_factor" valueReference="109" causality="parameter" variability="fixed" initial="exact" description="Dedendum of the basic rack per module: root radii, ISO 6336's C_B (iso6336, tooth-contact) (h_fP*)">
      <Real min="0.8" max="1.6" start="1.25"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="gear.root_radius_factor" valueReference="110" causality="parameter" variability="fixed" initial="exact" description="Tip radius of the basic rack per module: the undercut limit (iso6336, tooth-contact) (rho_fP*)">
      <Real min="0.0" max="0.6" start="0.38"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="gear.tip_diameter_pinion_m" valueReference="111" causality="parameter" variability="fixed" initial="exact" description="Tip diameter of the pinion as made; 0 is the basic rack's, d + 2 m_n (h_aP* + x) (iso6336, tooth-contact) (d_a1)">
      <Real unit="m" min="0.0" max="200.0" start="0.0"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="gear.tip_diameter_gear_m" valueReference="112" causality="parameter" variability="fixed" initial="exact" description="Tip diameter of gear 2 as made; 0 is the basic rack's (iso6336, tooth-contact) (d_a2)">
      <Real unit="m" min="0.0" max="200.0" start="0.0"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="gear.centre_distance_m" valueReference="113" causality="parameter" variability="fixed" initial="exact" description="Working centre distance; 0 is the zero-backlash distance of the profile shifts, a larger one opens backlash (iso6336, tooth-contact) (a_w)">
      <Real unit="m" min="0.0" max="200.0" start="0.0"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="gear.thickness_allowance_pinion_m" valueReference="114" causality="parameter" variability="fixed" initial="exact" description="Normal tooth thickness allowance of the pinion at its reference circle: how much thinner than nominal its teeth are made (iso6336, tooth-contact) (A_sn1)">
      <Real unit="m" min="0.0" max="0.01" start="0.0"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="gear.thickness_allowance_gear_m" valueReference="115" causality="parameter" variability="fixed" initial="exact" description="Normal tooth thickness allowance of gear 2 at its reference circle (iso6336, tooth-contact) (A_sn2)">
      <Real unit="m" min="0.0" max="0.01" start="0.0"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="gear.youngs_modulus_pa" valueReference="116" causality="parameter" variability="fixed" initial="exact" description="Young's modulus (Table 1; the dynamics use it with mesh.stiffness_model = iso6336 or tooth-contact) (E)">
      <Real unit="Pa" min="1.0" max="10000000000000.0" start="207000000000.0"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="gear.poisson_ratio" valueReference="117" causality="parameter" variability="fixed" initial="exact" description="Poisson's ratio: shear and Hertzian contact of the tooth pair (tooth-contact) (nu)">
      <Real min="0.0" max="0.49" start="0.3"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="gear.bore_radius_pinion_m" valueReference="118" causality="parameter" variability="fixed" initial="exact" description="Bore radius of the pinion: the fillet foundation under its teeth (tooth-contact; the paper gives none, 25 mm assumed) (r_int1)">
      <Real unit="m" min="1e-6" max="100.0" start="0.025"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="gear.bore_radius_gear_m" valueReference="119" causality="parameter" variability="fixed" initial="exact" description="Bore radius of gear 2: the fillet foundation under its teeth (tooth-contact; the paper gives none, 25 mm assumed) (r_int2)">
      <Real unit="m" min="1e-6" max="100.0" start="0.025"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="gear.density_kg_m3" valueReference="120" causality="parameter" variability="fixed" initial="exact" description="Density (Table 1; not used by the dynamics) (rho)">
      <Real unit="kg/m3" min="0.001" max="100000.0" start="7600.0"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="gear.gear_mass_kg" valueReference="121" causality="parameter" variability="fixed" initial="exact" description="Mass of one gear (Table 1; not used by the dynamics) (m_g)">
      <Real unit="kg" min="1e-6" max="1000000.0" start="2.8"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="gear.base_radius_pinion_m" valueReference="122" causality="parameter" variability="fixed" initial="exact" description="Base radius of the pinion (r1)">
      <Real unit="m" min="1e-6" max="100.0" start="0.07047"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="gear.base_radius_gear_m" valueReference="123" causality="parameter" variability="fixed" initial="exact" description="Base radius of gear 2 (r2)">
      <Real unit="m" min="1e-6" max="100.0" start="0.07047"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="gear.inertia_pinion_kg_m2" valueReference="124" causality="parameter" variability="fixed" initial="exact" description="Mass moment of inertia of the pinion (I1)">
      <Real unit="kg.m2" min="1e-12" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="gear.inertia_gear_kg_m2" valueReference="125" causality="parameter" variability="fixed" initial="exact" description="Mass moment of inertia of gear 2 (I2)">
      <Real unit="kg.m2" min="1e-12" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="gear.inertia_driver_kg_m2" valueReference="126" causality="parameter" variability="fixed" initial="exact" description="Inertia of the driver lumped on the input shaft (Ii)">
      <Real unit="kg.m2" min="0.0" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="gear.inertia_load_kg_m2" valueReference="127" causality="parameter" variability="fixed" initial="exact" description="Inertia of the load lumped on the output shaft (Io)">
      <Real unit="kg.m2" min="0.0" max="1000000000.0" start="0.007875"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="gear.backlash_m" valueReference="128" causality="parameter" variability="fixed" initial="exact" description="Total backlash along the line of action (Eq. 4 uses half of it, b); with gear.backlash_from = geometry the geometry's replaces it (2b)">
      <Real unit="m" displayUnit="um" min="0.0" max="0.1" start="0.0004"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="gear.backlash_from" valueReference="129" causality="parameter" variability="fixed" initial="exact" description="Where the backlash comes from: gear.backlash_m as given, or the geometry, from the centre distance and the tooth thickness allowances (iso6336, tooth-contact) (given, geometry)">
      <Enumeration declaredType="GearBacklashFrom" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="mesh.gear" valueReference="130" causality="parameter" variability="fixed" initial="exact" description="Mesh stiffness function: one full-width pair, the half-pitch phasing gear (Eq. 1), or general sub-pairs (normal, phasing, sub-pairs)">
      <Enumeration declaredType="MeshGear" min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="mesh.stiffness_model" valueReference="131" causality="parameter" variability="fixed" initial="exact" description="Where the mesh stiffness comes from: k0 and CR as given (rectangular), the geometry by ISO 6336-1 method B (iso6336), or tooth pairs along the path of contact by the potential energy method (tooth-contact) (rectangular, iso6336, tooth-contact)">
      <Enumeration declaredType="MeshStiffnessModel" min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="mesh.unit_load_n_per_m" valueReference="132" causality="parameter" variability="fixed" initial="exact" description="Unit load F_t K_A / b at which ISO 6336-1 evaluates the single stiffness (its load correction applies below 1e5 N/m; iso6336) (w_t)">
      <Real unit="N/m" min="100.0" max="1000000000.0" start="100000.0"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="mesh.mean_stiffness_n_m" valueReference="133" causality="parameter" variability="fixed" initial="exact" description="Mean mesh stiffness over a mesh cycle (rectangular model) (k0)">
      <Real unit="N/m" min="1.0" max="10000000000000.0" start="462100000.0"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="mesh.contact_ratio" valueReference="134" causality="parameter" variability="fixed" initial="exact" description="Contact ratio (normal and phasing gears, rectangular model) (CR)">
      <Real min="1.0" max="2.0" start="1.75"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="mesh.damping_ratio" valueReference="135" causality="parameter" variability="fixed" initial="exact" description="Mesh damping ratio of Eq. 5 (zeta)">
      <Real min="0.0" max="2.0" start="0.07"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="mesh.damping_basis" valueReference="136" causality="parameter" variability="fixed" initial="exact" description="Inertias Eq. 5 uses to turn the damping ratio into a coefficient (gear-inertias, system-inertias)">
      <Enumeration declaredType="MeshDampingBasis" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="mesh.damping_when" valueReference="137" causality="parameter" variability="fixed" initial="exact" description="When the mesh damping force acts (always, in-contact)">
      <Enumeration declaredType="MeshDampingWhen" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="mesh.fourier_terms" valueReference="138" causality="parameter" variability="fixed" initial="exact" description="Fourier terms of s(t) in Eq. 6; 0 is the exact sawtooth (L)">
      <Integer min="0" max="2000" start="30"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="mesh.stiffness_cells" valueReference="139" causality="parameter" variability="fixed" initial="exact" description="Cells per base pitch of the tooth-contact stiffness table (also cut where a pair enters or leaves) (N_c)">
      <Integer min="4" max="4096" start="128"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="mesh.helix_slices" valueReference="140" causality="parameter" variability="fixed" initial="exact" description="Slices of the face width of a helical gear (tooth-contact; a spur gear is one slice) (n_s)">
      <Integer min="1" max="64" start="16"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="mesh.tooth_stiffness_basis" valueReference="141" causality="parameter" variability="fixed" initial="exact" description="How each sub-pair's single-tooth stiffness is set (sub-pairs only) (mean-per-sub-pair, equal-tooth-stiffness)">
      <Enumeration declaredType="MeshToothStiffnessBasis" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="solver.method" valueReference="144" causality="parameter" variability="fixed" initial="exact" description="Time integration: the paper's fixed-step RK5, a reference mode cut at every event, or the exact event-driven solver (rk5, reference, exact)">
      <Enumeration declaredType="SolverMethod" min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="solver.step_s" valueReference="145" causality="parameter" variability="fixed" initial="exact" description="Time step: the RK5 step and the sample interval of every output (at most 1/omega_max) (h)">
      <Real unit="s" min="1e-9" max="0.01" start="1e-5"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="solver.reference_substeps" valueReference="146" causality="parameter" variability="fixed" initial="exact" description="RK5 sub-steps per step in the reference mode">
      <Integer min="1" max="1000" start="8"/>
    </ScalarVariable>
    <!-- 67 -->
    <ScalarVariable name="teeth.pitch_grade_pinion" valueReference="149" causality="parameter" variability="fixed" initial="exact" description="ISO 1328-1 flank tolerance class of the pinion's single pitch deviations, drawn at random within it (0: no pitch errors) (A_1)">
      <Integer min="0" max="11" start="0"/>
    </ScalarVariable>
    <!-- 68 -->
    <ScalarVariable name="teeth.pitch_grade_gear" valueReference="150" causality="parameter" variability="fixed" initial="exact" description="ISO 1328-1 flank tolerance class of gear 2's single pitch deviations (0: no pitch errors) (A_2)">
      <Integer min="0" max="11" start="0"/>
    </ScalarVariable>
    <!-- 69 -->
    <ScalarVariable name="teeth.pitch_seed" valueReference="151" causality="parameter" variability="fixed" initial="exact" description="Seed of the random pitch deviations: one seed, the same teeth on every face">
      <Integer min="0" max="1000000000" start="1"/>
    </ScalarVariable>
    <!-- 70 -->
    <ScalarVariable name="teeth.runout_pinion_m" valueReference="152" causality="parameter" variability="fixed" initial="exact" description="Eccentricity of the pinion: a transmission error of this amplitude at its shaft order (e_1)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 71 -->
    <ScalarVariable name="teeth.runout_gear_m" valueReference="153" causality="parameter" variability="fixed" initial="exact" description="Eccentricity of gear 2: a transmission error of this amplitude at its shaft order (e_2)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 72 -->
    <ScalarVariable name="teeth.runout_phase_pinion_deg" valueReference="154" causality="parameter" variability="fixed" initial="exact" description="Angle of the pinion's eccentricity, from its tooth 1 in its direction of rotation">
      <Real unit="deg" min="-360.0" max="360.0" start="0.0"/>
    </ScalarVariable>
    <!-- 73 -->
    <ScalarVariable name="teeth.runout_phase_gear_deg" valueReference="155" causality="parameter" variability="fixed" initial="exact" description="Angle of gear 2's eccentricity, from its tooth 1 in its direction of rotation">
      <Real unit="deg" min="-360.0" max="360.0" start="0.0"/>
    </ScalarVariable>
    <!-- 74 -->
    <ScalarVariable name="teeth.tip_relief_pinion_m" valueReference="156" causality="parameter" variability="fixed" initial="exact" description="Tip relief of every pinion tooth at its tip, along the line of action (at most 5 % of the module) (C_a1)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 75 -->
    <ScalarVariable name="teeth.tip_relief_gear_m" valueReference="157" causality="parameter" variability="fixed" initial="exact" description="Tip relief of every tooth of gear 2 at its tip (at most 5 % of the module) (C_a2)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 76 -->
    <ScalarVariable name="teeth.tip_relief_extent_pinion" valueReference="158" causality="parameter" variability="fixed" initial="exact" description="Share of the path of contact the pinion's tip relief covers, from its tip end (E) (L_a1)">
      <Real min="0.0" max="1.0" start="0.25"/>
    </ScalarVariable>
    <!-- 77 -->
    <ScalarVariable name="teeth.tip_relief_extent_gear" valueReference="159" causality="parameter" variability="fixed" initial="exact" description="Share of the path of contact gear 2's tip relief covers, from its tip end (A) (L_a2)">
      <Real min="0.0" max="1.0" start="0.25"/>
    </ScalarVariable>
    <!-- 78 -->
    <ScalarVariable name="teeth.root_relief_pinion_m" valueReference="160" causality="parameter" variability="fixed" initial="exact" description="Root relief of every pinion tooth at its root end of the path (A) (at most 5 % of the module) (C_f1)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 79 -->
    <ScalarVariable name="teeth.root_relief_gear_m" valueReference="161" causality="parameter" variability="fixed" initial="exact" description="Root relief of every tooth of gear 2 at its root end of the path (E) (at most 5 % of the module) (C_f2)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 80 -->
    <ScalarVariable name="teeth.root_relief_extent_pinion" valueReference="162" causality="parameter" variability="fixed" initial="exact" description="Share of the path the pinion's root relief covers, from its root end (with its tip relief at most the whole path) (L_f1)">
      <Real min="0.0" max="1.0" start="0.2"/>
    </ScalarVariable>
    <!-- 81 -->
    <ScalarVariable name="teeth.root_relief_extent_gear" valueReference="163" causality="parameter" variability="fixed" initial="exact" description="Share of the path gear 2's root relief covers, from its root end (with its tip relief at most the whole path) (L_f2)">
      <Real min="0.0" max="1.0" start="0.2"/>
    </ScalarVariable>
    <!-- 82 -->
    <ScalarVariable name="teeth.relief_shape" valueReference="164" causality="parameter" variability="fixed" initial="exact" description="How every relief grows over its extent: linearly or with the square of the distance from its start (linear, parabolic)">
      <Enumeration declaredType="TeethReliefShape" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 83 -->
    <ScalarVariable name="teeth.wear_pinion_m" valueReference="165" causality="parameter" variability="fixed" initial="exact" description="Uniform wear of every pinion tooth: its depth at the end of the path farthest from the pitch point, none at the pitch point, growing with the square of the distance (at most 5 % of the module)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 84 -->
    <ScalarVariable name="teeth.wear_gear_m" valueReference="166" causality="parameter" variability="fixed" initial="exact" description="Uniform wear of every tooth of gear 2 (at most 5 % of the module)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 85 -->
    <ScalarVariable name="teeth.crowning_pinion_m" valueReference="167" causality="parameter" variability="fixed" initial="exact" description="Lead crowning of every pinion tooth: removed at each end of the face width, growing with the square of the distance from its middle (tooth-contact, over mesh.helix_slices slices; at most 5 % of the module) (C_b1)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 86 -->
    <ScalarVariable name="teeth.crowning_gear_m" valueReference="168" causality="parameter" variability="fixed" initial="exact" description="Lead crowning of every tooth of gear 2 (tooth-contact; at most 5 % of the module) (C_b2)">
      <Real unit="m" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- 87 -->
    <ScalarVariable name="fault.gear" valueReference="169" causality="parameter" variability="fixed" initial="exact" description="The gear with the seeded tooth fault (none: every tooth healthy) (none, pinion, gear)">
      <Enumeration declaredType="FaultGear" min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 88 -->
    <ScalarVariable name="fault.kind" valueReference="170" causality="parameter" variability="fixed" initial="exact" description="The fault: a root crack (stiffness times 1 - severity), a spall (contact width times 1 - severity over fault.path_start..path_end), a chipped tip (that share of the path lost at the tip end), a missing tooth (crack, spall, chip, missing)">
      <Enumeration declaredType="FaultKind" min="1" max="4" start="1"/>
    </ScalarVariable>
    <!-- 89 -->
    <ScalarVariable name="fault.tooth" valueReference="171" causality="parameter" variability="fixed" initial="exact" description="The faulty tooth, from 1 (tooth 1 of each gear meet in the first mesh cycle); at most the gear's teeth">
      <Integer min="1" max="1000" start="1"/>
    </ScalarVariable>
    <!-- 90 -->
    <ScalarVariable name="fault.severity" valueReference="172" causality="parameter" variability="fixed" initial="exact" description="How bad the fault is: 0 the healthy tooth, 1 a crack or chip that takes the whole tooth">
      <Real min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- 91 -->
    <ScalarVariable name="fault.path_start" valueReference="173" causality="parameter" variability="fixed" initial="exact" description="Start of a spall on the path of contact, share of the path from its start A">
      <Real min="0.0" max="1.0" start="0.4"/>
    </ScalarVariable>
    <!-- 92 -->
    <ScalarVariable name="fault.path_end" valueReference="174" causality="parameter" variability="fixed" initial="exact" description="End of a spall on the path of contact, share of the path from A (above fault.path_start)">
      <Real min="0.0" max="1.0" start="0.6"/>
    </ScalarVariable>
    <!-- 93 -->
    <ScalarVariable name="fault.onset_s" valueReference="175" causality="parameter" variability="fixed" initial="exact" description="When the fault appears (0: from the start): the tooth is healthy before, faulty from the first solver step that starts at or after it">
      <Real unit="s" min="0.0" max="1000000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 94 -->
    <ScalarVariable name="coupling.mode" valueReference="500" causality="parameter" variability="fixed" initial="exact" description="How the stage couples: prescribed-speed (the paper: input speed commanded, torques in), flange (input flange kinematic through an input shaft, output flange torque-driven) or torque-driven (torque in at both flanges) (prescribed-speed, flange, torque-driven)">
      <Enumeration declaredType="CouplingMode" min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 95 -->
    <ScalarVariable name="coupling.shaft_stiffness_n_m_rad" valueReference="501" causality="parameter" variability="fixed" initial="exact" description="Torsional stiffness of the input shaft between the input flange and the pinion (flange mode)">
      <Real unit="N.m/rad" min="1e-6" max="1000000000000.0" start="100000.0"/>
    </ScalarVariable>
    <!-- 96 -->
    <ScalarVariable name="coupling.shaft_damping_n_m_s_rad" valueReference="502" causality="parameter" variability="fixed" initial="exact" description="Damping of the input shaft between the input flange and the pinion (flange mode)">
      <Real unit="N.m.s/rad" min="0.0" max="1000000000.0" start="5.0"/>
    </ScalarVariable>
    <!-- 97 -->
    <ScalarVariable name="coupling.torque_extrapolation" valueReference="503" causality="parameter" variability="fixed" initial="exact" description="How torque inputs vary within a communication step (flange and torque-driven modes): hold (FMI's convention) or linear (extrapolated from the last two communication points: second-order coupling for chains) (hold, linear)">
      <Enumeration declaredType="CouplingTorqueExtrapolation" min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 98 -->
    <ScalarVariable name="mesh.sub_pair_count" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="Number of sub-pairs used from the slots mesh.sub_pairs[1..16] (mesh.gear = sub-pairs)">
      <Integer min="0" max="16" start="0"/>
    </ScalarVariable>
    <!-- 99 -->
    <ScalarVariable name="mesh.sub_pairs[1].width_share" valueReference="300" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 100 -->
    <ScalarVariable name="mesh.sub_pairs[1].contact_ratio" valueReference="301" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 101 -->
    <ScalarVariable name="mesh.sub_pairs[1].phase" valueReference="302" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 102 -->
    <ScalarVariable name="mesh.sub_pairs[2].width_share" valueReference="310" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 103 -->
    <ScalarVariable name="mesh.sub_pairs[2].contact_ratio" valueReference="311" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 104 -->
    <ScalarVariable name="mesh.sub_pairs[2].phase" valueReference="312" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 105 -->
    <ScalarVariable name="mesh.sub_pairs[3].width_share" valueReference="320" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 106 -->
    <ScalarVariable name="mesh.sub_pairs[3].contact_ratio" valueReference="321" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 107 -->
    <ScalarVariable name="mesh.sub_pairs[3].phase" valueReference="322" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 108 -->
    <ScalarVariable name="mesh.sub_pairs[4].width_share" valueReference="330" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 109 -->
    <ScalarVariable name="mesh.sub_pairs[4].contact_ratio" valueReference="331" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 110 -->
    <ScalarVariable name="mesh.sub_pairs[4].phase" valueReference="332" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 111 -->
    <ScalarVariable name="mesh.sub_pairs[5].width_share" valueReference="340" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 112 -->
    <ScalarVariable name="mesh.sub_pairs[5].contact_ratio" valueReference="341" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 113 -->
    <ScalarVariable name="mesh.sub_pairs[5].phase" valueReference="342" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 114 -->
    <ScalarVariable name="mesh.sub_pairs[6].width_share" valueReference="350" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 115 -->
    <ScalarVariable name="mesh.sub_pairs[6].contact_ratio" valueReference="351" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 116 -->
    <ScalarVariable name="mesh.sub_pairs[6].phase" valueReference="352" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 117 -->
    <ScalarVariable name="mesh.sub_pairs[7].width_share" valueReference="360" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 118 -->
    <ScalarVariable name="mesh.sub_pairs[7].contact_ratio" valueReference="361" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 119 -->
    <ScalarVariable name="mesh.sub_pairs[7].phase" valueReference="362" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 120 -->
    <ScalarVariable name="mesh.sub_pairs[8].width_share" valueReference="370" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 121 -->
    <ScalarVariable name="mesh.sub_pairs[8].contact_ratio" valueReference="371" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 122 -->
    <ScalarVariable name="mesh.sub_pairs[8].phase" valueReference="372" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 123 -->
    <ScalarVariable name="mesh.sub_pairs[9].width_share" valueReference="380" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 124 -->
    <ScalarVariable name="mesh.sub_pairs[9].contact_ratio" valueReference="381" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 125 -->
    <ScalarVariable name="mesh.sub_pairs[9].phase" valueReference="382" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 126 -->
    <ScalarVariable name="mesh.sub_pairs[10].width_share" valueReference="390" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 127 -->
    <ScalarVariable name="mesh.sub_pairs[10].contact_ratio" valueReference="391" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 128 -->
    <ScalarVariable name="mesh.sub_pairs[10].phase" valueReference="392" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 129 -->
    <ScalarVariable name="mesh.sub_pairs[11].width_share" valueReference="400" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 130 -->
    <ScalarVariable name="mesh.sub_pairs[11].contact_ratio" valueReference="401" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 131 -->
    <ScalarVariable name="mesh.sub_pairs[11].phase" valueReference="402" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 132 -->
    <ScalarVariable name="mesh.sub_pairs[12].width_share" valueReference="410" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 133 -->
    <ScalarVariable name="mesh.sub_pairs[12].contact_ratio" valueReference="411" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 134 -->
    <ScalarVariable name="mesh.sub_pairs[12].phase" valueReference="412" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 135 -->
    <ScalarVariable name="mesh.sub_pairs[13].width_share" valueReference="420" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 136 -->
    <ScalarVariable name="mesh.sub_pairs[13].contact_ratio" valueReference="421" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 137 -->
    <ScalarVariable name="mesh.sub_pairs[13].phase" valueReference="422" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 138 -->
    <ScalarVariable name="mesh.sub_pairs[14].width_share" valueReference="430" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 139 -->
    <ScalarVariable name="mesh.sub_pairs[14].contact_ratio" valueReference="431" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 140 -->
    <ScalarVariable name="mesh.sub_pairs[14].phase" valueReference="432" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 141 -->
    <ScalarVariable name="mesh.sub_pairs[15].width_share" valueReference="440" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 142 -->
    <ScalarVariable name="mesh.sub_pairs[15].contact_ratio" valueReference="441" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 143 -->
    <ScalarVariable name="mesh.sub_pairs[15].phase" valueReference="442" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 144 -->
    <ScalarVariable name="mesh.sub_pairs[16].width_share" valueReference="450" causality="parameter" variability="fixed" initial="exact" description="Share of the total face width (the shares sum to 1)">
      <Real min="1e-6" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- 145 -->
    <ScalarVariable name="mesh.sub_pairs[16].contact_ratio" valueReference="451" causality="parameter" variability="fixed" initial="exact" description="Contact ratio of this sub-pair">
      <Real min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- 146 -->
    <ScalarVariable name="mesh.sub_pairs[16].phase" valueReference="452" causality="parameter" variability="fixed" initial="exact" description="Phase offset, fraction of the base pitch (half-pitch phasing is 0 and 0.5)">
      <Real min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 147 -->
    <ScalarVariable name="gear.backlash_from_code" valueReference="1129" causality="parameter" variability="fixed" initial="exact" description="gear.backlash_from as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: Where the backlash comes from: gear.backlash_m as given, or the geometry, from the centre distance and the tooth thickness allowances (iso6336, tooth-contact) (given, geometry)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 148 -->
    <ScalarVariable name="mesh.gear_code" valueReference="1130" causality="parameter" variability="fixed" initial="exact" description="mesh.gear as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: Mesh stiffness function: one full-width pair, the half-pitch phasing gear (Eq. 1), or general sub-pairs (normal, phasing, sub-pairs)">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 149 -->
    <ScalarVariable name="mesh.stiffness_model_code" valueReference="1131" causality="parameter" variability="fixed" initial="exact" description="mesh.stiffness_model as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: Where the mesh stiffness comes from: k0 and CR as given (rectangular), the geometry by ISO 6336-1 method B (iso6336), or tooth pairs along the path of contact by the potential energy method (tooth-contact) (rectangular, iso6336, tooth-contact)">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 150 -->
    <ScalarVariable name="mesh.damping_basis_code" valueReference="1136" causality="parameter" variability="fixed" initial="exact" description="mesh.damping_basis as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: Inertias Eq. 5 uses to turn the damping ratio into a coefficient (gear-inertias, system-inertias)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 151 -->
    <ScalarVariable name="mesh.damping_when_code" valueReference="1137" causality="parameter" variability="fixed" initial="exact" description="mesh.damping_when as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: When the mesh damping force acts (always, in-contact)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 152 -->
    <ScalarVariable name="mesh.tooth_stiffness_basis_code" valueReference="1141" causality="parameter" variability="fixed" initial="exact" description="mesh.tooth_stiffness_basis as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: How each sub-pair's single-tooth stiffness is set (sub-pairs only) (mean-per-sub-pair, equal-tooth-stiffness)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 153 -->
    <ScalarVariable name="solver.method_code" valueReference="1144" causality="parameter" variability="fixed" initial="exact" description="solver.method as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: Time integration: the paper's fixed-step RK5, a reference mode cut at every event, or the exact event-driven solver (rk5, reference, exact)">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 154 -->
    <ScalarVariable name="teeth.relief_shape_code" valueReference="1164" causality="parameter" variability="fixed" initial="exact" description="teeth.relief_shape as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: How every relief grows over its extent: linearly or with the square of the distance from its start (linear, parabolic)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 155 -->
    <ScalarVariable name="fault.gear_code" valueReference="1169" causality="parameter" variability="fixed" initial="exact" description="fault.gear as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: The gear with the seeded tooth fault (none: every tooth healthy) (none, pinion, gear)">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 156 -->
    <ScalarVariable name="fault.kind_code" valueReference="1170" causality="parameter" variability="fixed" initial="exact" description="fault.kind as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: The fault: a root crack (stiffness times 1 - severity), a spall (contact width times 1 - severity over fault.path_start..path_end), a chipped tip (that share of the path lost at the tip end), a missing tooth (crack, spall, chip, missing)">
      <Integer min="1" max="4" start="1"/>
    </ScalarVariable>
    <!-- 157 -->
    <ScalarVariable name="coupling.mode_code" valueReference="1500" causality="parameter" variability="fixed" initial="exact" description="coupling.mode as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: How the stage couples: prescribed-speed (the paper: input speed commanded, torques in), flange (input flange kinematic through an input shaft, output flange torque-driven) or torque-driven (torque in at both flanges) (prescribed-speed, flange, torque-driven)">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 158 -->
    <ScalarVariable name="coupling.torque_extrapolation_code" valueReference="1503" causality="parameter" variability="fixed" initial="exact" description="coupling.torque_extrapolation as an Integer (items numbered from 1 in the order listed), for masters without FMI Enumerations: How torque inputs vary within a communication step (flange and torque-driven modes): hold (FMI's convention) or linear (extrapolated from the last two communication points: second-order coupling for chains) (hold, linear)">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 159 -->
    <ScalarVariable name="derived.reference_radius_pinion_m" valueReference="700" causality="calculatedParameter" variability="fixed" initial="calculated" description="Reference (pitch) radius of the pinion, z m_t / 2">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 160 -->
    <ScalarVariable name="derived.reference_radius_gear_m" valueReference="701" causality="calculatedParameter" variability="fixed" initial="calculated" description="Reference (pitch) radius of gear 2">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 161 -->
    <ScalarVariable name="derived.base_radius_pinion_m" valueReference="702" causality="calculatedParameter" variability="fixed" initial="calculated" description="Base radius of the pinion by the geometry, r cos(alpha_t)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 162 -->
    <ScalarVariable name="derived.base_radius_gear_m" valueReference="703" causality="calculatedParameter" variability="fixed" initial="calculated" description="Base radius of gear 2 by the geometry">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 163 -->
    <ScalarVariable name="derived.tip_radius_pinion_m" valueReference="704" causality="calculatedParameter" variability="fixed" initial="calculated" description="Tip radius of the pinion (the given tip diameter's half, or the basic rack's)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 164 -->
    <ScalarVariable name="derived.tip_radius_gear_m" valueReference="705" causality="calculatedParameter" variability="fixed" initial="calculated" description="Tip radius of gear 2">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 165 -->
    <ScalarVariable name="derived.root_radius_pinion_m" valueReference="706" causality="calculatedParameter" variability="fixed" initial="calculated" description="Root radius of the pinion, r - m_n (h_fP* - x)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 166 -->
    <ScalarVariable name="derived.root_radius_gear_m" valueReference="707" causality="calculatedParameter" variability="fixed" initial="calculated" description="Root radius of gear 2">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 167 -->
    <ScalarVariable name="derived.working_pressure_angle_rad" valueReference="708" causality="calculatedParameter" variability="fixed" initial="calculated" description="Working transverse pressure angle alpha_wt">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 168 -->
    <ScalarVariable name="derived.centre_distance_m" valueReference="709" causality="calculatedParameter" variability="fixed" initial="calculated" description="Working centre distance a_w (given, or the zero-backlash one of the shifts)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 169 -->
    <ScalarVariable name="derived.base_pitch_m" valueReference="710" causality="calculatedParameter" variability="fixed" initial="calculated" description="Transverse base pitch p_bt = pi m_t cos(alpha_t)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 170 -->
    <ScalarVariable name="derived.path_a_m" valueReference="711" causality="calculatedParameter" variability="fixed" initial="calculated" description="Path of contact: A (contact starts, gear 2's tip) from T1 along the line of action">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 171 -->
    <ScalarVariable name="derived.path_b_m" valueReference="712" causality="calculatedParameter" variability="fixed" initial="calculated" description="Path of contact: B (single pair contact starts) from T1">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 172 -->
    <ScalarVariable name="derived.path_c_m" valueReference="713" causality="calculatedParameter" variability="fixed" initial="calculated" description="Path of contact: C (pitch point) from T1">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 173 -->
    <ScalarVariable name="derived.path_d_m" valueReference="714" causality="calculatedParameter" variability="fixed" initial="calculated" description="Path of contact: D (single pair contact ends) from T1">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 174 -->
    <ScalarVariable name="derived.path_e_m" valueReference="715" causality="calculatedParameter" variability="fixed" initial="calculated" description="Path of contact: E (contact ends, the pinion's tip) from T1">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 175 -->
    <ScalarVariable name="derived.transverse_contact_ratio" valueReference="716" causality="calculatedParameter" variability="fixed" initial="calculated" description="Transverse contact ratio eps_alpha">
      <Real/>
    </ScalarVariable>
    <!-- 176 -->
    <ScalarVariable name="derived.overlap_ratio" valueReference="717" causality="calculatedParameter" variability="fixed" initial="calculated" description="Overlap ratio eps_beta = b sin(beta) / (pi m_n)">
      <Real/>
    </ScalarVariable>
    <!-- 177 -->
    <ScalarVariable name="derived.total_contact_ratio" valueReference="718" causality="calculatedParameter" variability="fixed" initial="calculated" description="Total contact ratio eps_gamma = eps_alpha + eps_beta">
      <Real/>
    </ScalarVariable>
    <!-- 178 -->
    <ScalarVariable name="derived.tangential_force_n" valueReference="719" causality="calculatedParameter" variability="fixed" initial="calculated" description="Nominal tangential force at the pinion's reference circle F_t = Ti / r (the start value of the input torque)">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 179 -->
    <ScalarVariable name="derived.backlash_geometry_m" valueReference="720" causality="calculatedParameter" variability="fixed" initial="calculated" description="Transverse backlash along the line of action the centre distance and the thickness allowances leave (the model's 2b with gear.backlash_from = geometry)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 180 -->
    <ScalarVariable name="derived.backlash_m" valueReference="721" causality="calculatedParameter" variability="fixed" initial="calculated" description="Total backlash 2b the model uses">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 181 -->
    <ScalarVariable name="derived.mean_stiffness_n_m" valueReference="722" causality="calculatedParameter" variability="fixed" initial="calculated" description="Mean mesh stiffness k0 the model uses (as given, ISO 6336-1's, or the tooth-contact table's mean)">
      <Real unit="N/m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies="" dependenciesKind=""/>
      <Unknown index="7" dependencies="" dependenciesKind=""/>
      <Unknown index="8" dependencies="" dependenciesKind=""/>
      <Unknown index="9" dependencies="" dependenciesKind=""/>
      <Unknown index="10" dependencies="" dependenciesKind=""/>
      <Unknown index="11" dependencies="" dependenciesKind=""/>
      <Unknown index="12" dependencies="" dependenciesKind=""/>
      <Unknown index="13" dependencies="" dependenciesKind=""/>
      <Unknown index="14" dependencies="" dependenciesKind=""/>
      <Unknown index="15" dependencies="" dependenciesKind=""/>
      <Unknown index="16" dependencies="" dependenciesKind=""/>
      <Unknown index="17" dependencies="" dependenciesKind=""/>
      <Unknown index="18" dependencies="" dependenciesKind=""/>
      <Unknown index="19" dependencies="" dependenciesKind=""/>
      <Unknown index="20" dependencies="2 3 5" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="21" dependencies="4" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="159"/>
      <Unknown index="160"/>
      <Unknown index="161"/>
      <Unknown index="162"/>
      <Unknown index="163"/>
      <Unknown index="164"/>
      <Unknown index="165"/>
      <Unknown index="166"/>
      <Unknown index="167"/>
      <Unknown index="168"/>
      <Unknown index="169"/>
      <Unknown index="170"/>
      <Unknown index="171"/>
      <Unknown index="172"/>
      <Unknown index="173"/>
      <Unknown index="174"/>
      <Unknown index="175"/>
      <Unknown index="176"/>
      <Unknown index="177"/>
      <Unknown index="178"/>
      <Unknown index="179"/>
      <Unknown index="180"/>
      <Unknown index="181"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
