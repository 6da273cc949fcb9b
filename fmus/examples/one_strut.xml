<?xml version="1.0" encoding="UTF-8"?>
<!-- Hand-written model description of the one-strut "vendor" FMU (fmus/examples/one_strut.c):
     one component, its own units (mm, mm/s, kN, bar absolute, L/min), extension-positive
     displacement and velocity, a force positive resisting compression, value references
     that are not the indices, state save/restore, any communication step. -->
<fmiModelDescription fmiVersion="2.0" modelName="OneStrut" guid="{2b7f9e10-4c3a-4f1e-8d55-51c0ffee0001}"
    description="One hydropneumatic strut: gas spring, linear damper, end stops (vendor conventions)"
    generationTool="hand-written C" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="one_strut" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="false" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
    <Unit name="mm/s"><BaseUnit m="1" s="-1" factor="0.001"/></Unit>
    <Unit name="kN"><BaseUnit kg="1" m="1" s="-2" factor="1000"/></Unit>
    <Unit name="bar"><BaseUnit kg="1" m="-1" s="-2" factor="100000"/></Unit>
    <Unit name="L/min"><BaseUnit m="3" s="-1" factor="1.6666666666666667e-05"/></Unit>
    <Unit name="mm2"><BaseUnit m="2" factor="1e-6"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="N.s/mm"><BaseUnit kg="1" s="-1" factor="1000"/></Unit>
    <Unit name="N/mm"><BaseUnit kg="1" s="-2" factor="1000"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="rod_displacement" valueReference="1001" causality="input" variability="continuous" description="Rod displacement from the pre-charge position, extension positive">
      <Real unit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="rod_velocity" valueReference="1002" causality="input" variability="continuous" description="Rod velocity, extension positive">
      <Real unit="mm/s" start="0.0"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="rod_force" valueReference="2001" causality="output" variability="continuous" description="Rod force, positive resisting compression (pushes the rod out)">
      <Real unit="kN"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="gas_pressure" valueReference="2002" causality="output" variability="continuous" description="Gas pressure, absolute">
      <Real unit="bar"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="oil_flow" valueReference="2003" causality="output" variability="continuous" description="Oil flow out of the cylinder, positive in compression">
      <Real unit="L/min"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="stop_contact" valueReference="2004" causality="output" variability="discrete" description="End stop: +1 compression limit, -1 extension limit, 0 free">
      <Integer/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="piston_area" valueReference="3001" causality="parameter" variability="fixed" initial="exact" description="Area the gas acts on">
      <Real unit="mm2" start="2827.4333882308138" min="1"/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="oil_area" valueReference="3002" causality="parameter" variability="fixed" initial="exact" description="Annulus area the oil flows from">
      <Real unit="mm2" start="863.9379797371932" min="0"/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="precharge_pressure" valueReference="3003" causality="parameter" variability="fixed" initial="exact" description="Gas pre-charge pressure, absolute">
      <Real unit="bar" start="8.01325" min="1.01325"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="gas_length" valueReference="3004" causality="parameter" variability="fixed" initial="exact" description="Gas column length at pre-charge">
      <Real unit="mm" start="85.0" min="2"/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="polytropic_index" valueReference="3005" causality="parameter" variability="fixed" initial="exact" description="Polytropic index of the gas">
      <Real unit="1" start="1.3" min="1" max="1.7"/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="damping" valueReference="3006" causality="parameter" variability="fixed" initial="exact" description="Damping coefficient on the compression rate">
      <Real unit="N.s/mm" start="3.0" min="0"/>
    </ScalarVariable>
    <!-- 13 --><ScalarVariable name="compression_limit" valueReference="3007" causality="parameter" variability="fixed" initial="exact" description="Compression at which the top stop is met">
      <Real unit="mm" start="75.0" min="0"/>
    </ScalarVariable>
    <!-- 14 --><ScalarVariable name="extension_limit" valueReference="3008" causality="parameter" variability="fixed" initial="exact" description="Extension at which the bottom stop is met">
      <Real unit="mm" start="70.0" min="0"/>
    </ScalarVariable>
    <!-- 15 --><ScalarVariable name="stop_stiffness" valueReference="3009" causality="parameter" variability="fixed" initial="exact" description="End stop contact stiffness">
      <Real unit="N/mm" start="20000.0" min="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="1 2"/>
      <Unknown index="4" dependencies="1"/>
      <Unknown index="5" dependencies="2"/>
      <Unknown index="6" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="1 2"/>
      <Unknown index="4" dependencies="1"/>
      <Unknown index="5" dependencies="2"/>
      <Unknown index="6" dependencies="1"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
