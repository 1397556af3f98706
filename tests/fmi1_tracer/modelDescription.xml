<?xml version="1.0" encoding="utf-8"?>
<!-- The tracing FMI 1.0 co-simulation FMU of tests/test_osp_master.py (tracer.c). -->
<fmiModelDescription fmiVersion="1.0" modelName="Tracer" modelIdentifier="Tracer"
                     guid="{5d3c1f0e-7a52-4c3b-9b1e-0f1e2d3c4b5a}"
                     numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" variability="continuous" causality="input"><Real start="7"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" variability="continuous" causality="output"><Real start="5"/></ScalarVariable>
    <ScalarVariable name="p" valueReference="2" variability="parameter" causality="internal"><Real start="3"/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
