<?xml version="1.0" encoding="UTF-8"?>
<!-- A DC motor position servo, hand-written as a third-party vendor might export it:
     the outputs are in degrees and rpm, not in SI units. Co-Simulation only. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="dc_motor_deg"
  guid="{79e80c7f-4f31-45b9-87fe-2b38b8d5655a}"
  description="DC motor position servo: saturated voltage input, shaft angle [deg] and speed [rpm] outputs"
  generationTool="hand-written"
  version="1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="dc_motor_deg"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="dc_motor_deg.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="deg">
      <BaseUnit rad="1" factor="0.017453292519943295"/>
    </Unit>
    <Unit name="rpm">
      <BaseUnit rad="1" s="-1" factor="0.10471975511965977"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad/(s.V)">
      <BaseUnit kg="-1" m="-2" s="2" A="1" rad="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error"/>
  </LogCategories>

  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.001"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="V" valueReference="0" causality="input" variability="continuous"
                    description="Armature voltage command, saturated to +-V_max">
      <Real unit="V" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="angle" valueReference="1" causality="output" variability="continuous"
                    initial="calculated" description="Measured shaft angle (sensor zero offset included)">
      <Real unit="deg"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="speed" valueReference="2" causality="output" variability="continuous"
                    initial="calculated" description="Shaft speed">
      <Real unit="rpm"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="K" valueReference="3" causality="parameter" variability="fixed"
                    initial="exact" description="Steady-state speed per volt">
      <Real unit="rad/(s.V)" start="15.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="tau" valueReference="4" causality="parameter" variability="fixed"
                    initial="exact" description="Mechanical time constant (must be positive)">
      <Real unit="s" start="0.05"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="V_max" valueReference="5" causality="parameter" variability="fixed"
                    initial="exact" description="Input saturation limit (must be positive)">
      <Real unit="V" start="10.0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="offset" valueReference="6" causality="parameter" variability="fixed"
                    initial="exact" description="Angle sensor zero offset">
      <Real unit="deg" start="12.5"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="theta0" valueReference="7" causality="parameter" variability="fixed"
                    initial="exact" description="Initial shaft angle">
      <Real unit="deg" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <!-- no direct feedthrough: both outputs are functions of the state only -->
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <!-- at initialization the angle is theta0 + offset, the speed is zero -->
    <InitialUnknowns>
      <Unknown index="2" dependencies="7 8"/>
      <Unknown index="3" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
