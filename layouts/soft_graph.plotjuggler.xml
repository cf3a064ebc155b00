<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="pressures" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.500000;0.500000" count="2">
     <DockArea name="measured [Pa]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/bellow1/pressure/fluid_pressure" color="#1f77b4"/>
       <curve name="/bellow2/pressure/fluid_pressure" color="#ff7f0e"/>
       <curve name="/bellow3/pressure/fluid_pressure" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="commanded [Pa]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/pressure/command/data[0]" color="#1f77b4"/>
       <curve name="/pressure/command/data[1]" color="#ff7f0e"/>
       <curve name="/pressure/command/data[2]" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="states vs model" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="elongation [-]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/joint_states/link1_elongation/position" color="#1f77b4"/>
       <curve name="/model/joint_states/link1_elongation/position" color="#ff7f0e"/>
       <curve name="/sim/joint_states/link1_elongation/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="curvature x [1/m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/joint_states/link1_curvature_x/position" color="#1f77b4"/>
       <curve name="/model/joint_states/link1_curvature_x/position" color="#ff7f0e"/>
       <curve name="/sim/joint_states/link1_curvature_x/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="curvature y [1/m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/joint_states/link1_curvature_y/position" color="#1f77b4"/>
       <curve name="/model/joint_states/link1_curvature_y/position" color="#ff7f0e"/>
       <curve name="/sim/joint_states/link1_curvature_y/position" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="errors" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="controller error">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/pbac/error/link1_elongation/position" color="#1f77b4"/>
       <curve name="/pbac/error/link1_curvature_x/position" color="#ff7f0e"/>
       <curve name="/pbac/error/link1_curvature_y/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="model error">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/model/error/link1_elongation/position" color="#1f77b4"/>
       <curve name="/model/error/link1_curvature_x/position" color="#ff7f0e"/>
       <curve name="/model/error/link1_curvature_y/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="model nrmse [-]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/model/nrmse/data" color="#1f77b4"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="tip" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.500000;0.500000" count="2">
     <DockArea name="tip marker [m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/tip/position/point/x" color="#1f77b4"/>
       <curve name="/tip/position/point/y" color="#ff7f0e"/>
       <curve name="/tip/position/point/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="IMU gyro [rad/s]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/imu/data/angular_velocity/x" color="#1f77b4"/>
       <curve name="/imu/data/angular_velocity/y" color="#ff7f0e"/>
       <curve name="/imu/data/angular_velocity/z" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad ROS2 bags">
   <use_header_stamp value="true"/>
  </plugin>
 </Plugins>
 <customMathEquations/>
 <snippets/>
</root>
