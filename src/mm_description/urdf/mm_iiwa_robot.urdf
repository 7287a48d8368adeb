<?xml version="1.0"?>
<!-- The KUKA LBR iiwa 7 arm of pybullet_data's kuka_iiwa/model.urdf, under this licence:
LICENSE:
Copyright (c) 2015, Robert Krug & Todor Stoyanov, AASS Research Center,
Orebro University, Sweden
All rights reserved.

Redistribution and use in source and binary forms, with or without
modification, are permitted provided that the following conditions are
met:

1. Redistributions of source code must retain the above copyright notice,
  this list of conditions and the following disclaimer.

2. Redistributions in binary form must reproduce the above copyright
  notice, this list of conditions and the following disclaimer in the
  documentation and/or other materials provided with the distribution.

THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS
IS" AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO,
THE IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR
PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR
CONTRIBUTORS BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL,
EXEMPLARY, OR CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO,
PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR
PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF
LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING
NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS
SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
-->
<robot name="iiwa">
<material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
<material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
<material name="orange"><color rgba="1 0.5 0.1 1"/></material>
<link name="base_link"><inertial><origin xyz="-0.15 0 0.08" rpy="0 0 0"/><mass value="40"/><inertia ixx="0.666666667" ixy="0" ixz="0" iyy="2.26666667" iyz="0" izz="2.66666667"/></inertial><visual><origin xyz="-0.15000000000000002 0 0.08"/><geometry><box size="0.8 0.4 0.2"/></geometry><material name="grey"/></visual><collision><origin xyz="-0.15000000000000002 0 0.08"/><geometry><box size="0.8 0.4 0.2"/></geometry></collision></link>
<link name="left_wheel"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.00541666667" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.00541666667"/></inertial><visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual><collision><geometry><sphere radius="0.1"/></geometry></collision></link><joint name="left_wheel_joint" type="continuous"><parent link="base_link"/><child link="left_wheel"/><origin xyz="0 0.25 0"/><axis xyz="0 1 0"/><dynamics damping="0" friction="0"/></joint>
<link name="right_wheel"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.00541666667" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.00541666667"/></inertial><visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual><collision><geometry><sphere radius="0.1"/></geometry></collision></link><joint name="right_wheel_joint" type="continuous"><parent link="base_link"/><child link="right_wheel"/><origin xyz="0 -0.25 0"/><axis xyz="0 1 0"/><dynamics damping="0" friction="0"/></joint>
<link name="left_caster"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/></inertial><visual><geometry><sphere radius="0.05"/></geometry><material name="dark"/></visual><collision><geometry><sphere radius="0.05"/></geometry></collision></link><joint name="left_caster_joint" type="fixed"><parent link="base_link"/><child link="left_caster"/><origin xyz="-0.5 0.15 -0.05"/></joint>
<link name="right_caster"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/></inertial><visual><geometry><sphere radius="0.05"/></geometry><material name="dark"/></visual><collision><geometry><sphere radius="0.05"/></geometry></collision></link><joint name="right_caster_joint" type="fixed"><parent link="base_link"/><child link="right_caster"/><origin xyz="-0.5 -0.15 -0.05"/></joint>
<joint name="arm_mount" type="fixed"><parent link="base_link"/><child link="lbr_iiwa_link_0"/><origin xyz="-0.1 0 0.18000000000000002"/></joint>
<link name="lbr_iiwa_link_0">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.1 0 0.07" />
      
      <mass value="0.0" />
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_1" type="revolute">
    <parent link="lbr_iiwa_link_0" />
    <child link="lbr_iiwa_link_1" />
    <origin rpy="0 0 0" xyz="0 0 0.1575" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.96705972839" upper="2.96705972839" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_1">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.03 0.12" />
      <mass value="4" />
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.02" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_2" type="revolute">
    <parent link="lbr_iiwa_link_1" />
    <child link="lbr_iiwa_link_2" />
    <origin rpy="1.57079632679   0 3.14159265359" xyz="0 0 0.2025" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.09439510239" upper="2.09439510239" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_2">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0003 0.059 0.042" />
      <mass value="4" />
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.044" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_3" type="revolute">
    <parent link="lbr_iiwa_link_2" />
    <child link="lbr_iiwa_link_3" />
    <origin rpy="1.57079632679 0 3.14159265359" xyz="0 0.2045 0" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.96705972839" upper="2.96705972839" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_3">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.03 0.13" />
      <mass value="3" />
      <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.01" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_4" type="revolute">
    <parent link="lbr_iiwa_link_3" />
    <child link="lbr_iiwa_link_4" />
    <origin rpy="1.57079632679 0 0" xyz="0 0 0.2155" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.09439510239" upper="2.09439510239" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_4">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.067 0.034" />
      <mass value="2.7" />
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.029" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_5" type="revolute">
    <parent link="lbr_iiwa_link_4" />
    <child link="lbr_iiwa_link_5" />
    <origin rpy="-1.57079632679 3.14159265359 0" xyz="0 0.1845 0" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.96705972839" upper="2.96705972839" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_5">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0001 0.021 0.076" />
      <mass value="1.7" />
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.005" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_6" type="revolute">
    <parent link="lbr_iiwa_link_5" />
    <child link="lbr_iiwa_link_6" />
    <origin rpy="1.57079632679 0 0" xyz="0 0 0.2155" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-2.09439510239" upper="2.09439510239" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_6">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.0006 0.0004" />
      <mass value="1.8" />
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.0036" iyz="0" izz="0.0047" />
    </inertial>
    </link>
<joint name="lbr_iiwa_joint_7" type="revolute">
    <parent link="lbr_iiwa_link_6" />
    <child link="lbr_iiwa_link_7" />
    <origin rpy="-1.57079632679 3.14159265359 0" xyz="0 0.081 0" />
    <axis xyz="0 0 1" />
    <limit effort="300" lower="-3.05432619099" upper="3.05432619099" velocity="10" />
    </joint>
<link name="lbr_iiwa_link_7">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.02" />
      <mass value="0.3" />
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001" />
    </inertial>
    </link>
</robot>
