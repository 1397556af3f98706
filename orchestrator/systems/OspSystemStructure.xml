<?xml version="1.0" encoding="UTF-8"?>
<!-- The default system of the Vereniki suite (docs/interfaces.md): the plant, the
     backstepping controller and the thrust allocator. FMU sources are relative to this file;
     the orchestrator also looks in build/fmus/. libcosim 0.11 needs the Algorithm element. -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.05</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="plant" source="VerenikiPlant.fmu" stepSize="0.05"/>
    <Simulator name="controller" source="BacksteppingController.fmu" stepSize="0.05"/>
    <Simulator name="allocator" source="ThrustAllocator.fmu" stepSize="0.05"/>
  </Simulators>
  <Connections>
    <VariableConnection>
      <Variable simulator="plant" name="pose_meas.x"/>
      <Variable simulator="allocator" name="pose_meas.x"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="pose_meas.y"/>
      <Variable simulator="allocator" name="pose_meas.y"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="gnss_ok"/>
      <Variable simulator="controller" name="gnss_ok"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_ok.A"/>
      <Variable simulator="allocator" name="jet_ok.A"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_ok.B"/>
      <Variable simulator="allocator" name="jet_ok.B"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_ok.C"/>
      <Variable simulator="allocator" name="jet_ok.C"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_angle.A"/>
      <Variable simulator="allocator" name="jet_angle.A"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_angle.B"/>
      <Variable simulator="allocator" name="jet_angle.B"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="plant" name="jet_angle.C"/>
      <Variable simulator="allocator" name="jet_angle.C"/>
    </VariableConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="plant" name="pose_meas"/>
      <VariableGroup simulator="controller" name="pose_meas"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="plant" name="velocity_meas"/>
      <VariableGroup simulator="controller" name="velocity_meas"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="plant" name="tau_c"/>
      <VariableGroup simulator="controller" name="tau_c"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="controller" name="tau_cmd"/>
      <VariableGroup simulator="allocator" name="tau_cmd"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="allocator" name="jet_A_command"/>
      <VariableGroup simulator="plant" name="jet_A_command"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="allocator" name="jet_B_command"/>
      <VariableGroup simulator="plant" name="jet_B_command"/>
    </VariableGroupConnection>
    <VariableGroupConnection>
      <VariableGroup simulator="allocator" name="jet_C_command"/>
      <VariableGroup simulator="plant" name="jet_C_command"/>
    </VariableGroupConnection>
  </Connections>
</OspSystemStructure>
