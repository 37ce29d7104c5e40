<?xml version="1.0"?>
<robot name="rh8d_right">
  <mujoco><compiler fusestatic="false"/></mujoco>
  <material name="rh8d_shell"><color rgba="0.75 0.75 0.75 1"/></material>
  <material name="rh8d_pad"><color rgba="0.2 0.4 0.8 1"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.291666667e-05" ixy="0" ixz="0" iyy="1.291666667e-05" iyz="0" izz="2.25e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="wrist_rotation" type="revolute">
    <parent link="base"/>
    <child link="forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="2.5" velocity="4.76116"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 0.085" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0009600319149" ixy="0" ixz="0" iyy="0.0009600319149" iyz="0" izz="0.0002304042553"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.085" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.11"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.085" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="wrist_adduction" type="revolute">
    <parent link="forearm"/>
    <child link="palm_axis"/>
    <origin xyz="0 0 0.184" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7854" upper="0.7854" effort="2.5" velocity="2.38058"/>
  </joint>
  <link name="palm_axis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9e-06" ixy="0" ixz="0" iyy="9e-06" iyz="0" izz="9e-06"/>
    </inertial>
  </link>
  <joint name="wrist_flexion" type="revolute">
    <parent link="palm_axis"/>
    <child link="palm"/>
    <origin xyz="0 0 0" rpy="0 1.5708 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7854" upper="0.7854" effort="2.5" velocity="2.38058"/>
  </joint>
  <link name="palm">
    <inertial>
      <origin xyz="0.0113828214 0.03744803115 0.00016157865" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000314897786" ixy="0" ixz="0" iyy="0.0001902872823" iyz="0" izz="0.0001558605037"/>
    </inertial>
    <visual>
      <origin xyz="0.0113828214 0.03744803115 0.00016157865" rpy="0 0 0"/>
      <geometry><box size="0.025 0.0748960623 0.0835852337"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0.0113828214 0.03744803115 0.00016157865" rpy="0 0 0"/>
      <geometry><box size="0.025 0.0748960623 0.0835852337"/></geometry>
    </collision>
  </link>
  <joint name="thumb_adduction" type="revolute">
    <parent link="palm"/>
    <child link="thumb_base"/>
    <origin xyz="-0.0083412575 0.0157859987 0.0379541955" rpy="-2.54680616 -0.60124514 0.33418237"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.6" upper="0.7854" effort="2.5" velocity="2.0996"/>
  </joint>
  <link name="thumb_base">
    <inertial>
      <origin xyz="0 -0.00558222135 0.002745146" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1.24935058e-06" ixy="0" ixz="0" iyy="7.1108581e-07" iyz="2.6470025e-07" izz="1.11918003e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00558222135 0.002745146" rpy="1.113757685 0 0"/>
      <geometry><cylinder radius="0.008" length="0.01244138606"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00558222135 0.002745146" rpy="1.113757685 0 0"/>
      <geometry><cylinder radius="0.008" length="0.01244138606"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0111644427 0.005490292" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0111644427 0.005490292" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="thumb_flexion" type="revolute">
    <parent link="thumb_base"/>
    <child link="thumb_proximal_link"/>
    <origin xyz="0 -0.0111644427 0.005490292" rpy="1.57079633 -1.01753528 -1.57079633"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.8" effort="2" velocity="1.21242"/>
  </joint>
  <link name="thumb_proximal_link">
    <inertial>
      <origin xyz="0 -0.0107929964 0" rpy="0 0 0"/>
      <mass value="0.0377"/>
      <inertia ixx="3.96245932e-06" ixy="0" ixz="0" iyy="1.12660338e-06" iyz="0" izz="3.96245932e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0107929964 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0215859928"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0107929964 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0215859928"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0215859928 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0215859928 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="thumb_medial" type="revolute">
    <parent link="thumb_proximal_link"/>
    <child link="thumb_middle_link"/>
    <origin xyz="0 -0.0215859928 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="thumb_flexion" multiplier="1.9625" offset="0"/>
  </joint>
  <link name="thumb_middle_link">
    <inertial>
      <origin xyz="0 -0.0107929964 0" rpy="0 0 0"/>
      <mass value="0.0377"/>
      <inertia ixx="3.96245932e-06" ixy="0" ixz="0" iyy="1.12660338e-06" iyz="0" izz="3.96245932e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0107929964 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0215859928"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0107929964 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0215859928"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0215859928 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0215859928 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="thumb_distal" type="revolute">
    <parent link="thumb_middle_link"/>
    <child link="thumb_tip"/>
    <origin xyz="0 -0.0215859928 0" rpy="0 0 0.078"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.4" effort="2" velocity="0.606209"/>
    <mimic joint="thumb_flexion" multiplier="0.5" offset="0"/>
  </joint>
  <link name="thumb_tip">
    <inertial>
      <origin xyz="0 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.0135"/>
      <inertia ixx="9.5686502e-07" ixy="0" ixz="0" iyy="3.9538013e-07" iyz="0" izz="9.5686502e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="thumb_pad" type="fixed">
    <parent link="thumb_tip"/>
    <child link="thumb_pad"/>
    <origin xyz="0.00674 -0.01638 0" rpy="0 0 -0.35"/>
  </joint>
  <link name="thumb_pad">
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="0.0015"/>
      <inertia ixx="2.26875e-08" ixy="0" ixz="0" iyy="1.184375e-08" iyz="0" izz="1.184375e-08"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
      <material name="rh8d_pad"/>
    </visual>
    <collision>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
    </collision>
  </link>
  <joint name="index_flexion" type="revolute">
    <parent link="palm"/>
    <child link="index_proximal_link"/>
    <origin xyz="-0.0043044918 0.0812907302 0.0367863551" rpy="-0.08267713 0.17715231 -2.93857995"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
  </joint>
  <link name="index_proximal_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.046"/>
      <inertia ixx="5.97202159e-06" ixy="0" ixz="0" iyy="1.38606333e-06" iyz="0" izz="5.97202159e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="index_medial" type="revolute">
    <parent link="index_proximal_link"/>
    <child link="index_middle_link"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 -0.015"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="index_flexion" multiplier="1" offset="0"/>
  </joint>
  <link name="index_middle_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.026"/>
      <inertia ixx="3.37549046e-06" ixy="0" ixz="0" iyy="7.834271e-07" iyz="0" izz="3.37549046e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="index_distal" type="revolute">
    <parent link="index_middle_link"/>
    <child link="index_tip"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="2" velocity="1.51552"/>
    <mimic joint="index_flexion" multiplier="0.63694" offset="0"/>
  </joint>
  <link name="index_tip">
    <inertial>
      <origin xyz="0 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.0135"/>
      <inertia ixx="9.5686502e-07" ixy="0" ixz="0" iyy="3.9538013e-07" iyz="0" izz="9.5686502e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="index_pad" type="fixed">
    <parent link="index_tip"/>
    <child link="index_pad"/>
    <origin xyz="0.00674 -0.01638 0" rpy="0 0 -0.35"/>
  </joint>
  <link name="index_pad">
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="0.0015"/>
      <inertia ixx="2.26875e-08" ixy="0" ixz="0" iyy="1.184375e-08" iyz="0" izz="1.184375e-08"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
      <material name="rh8d_pad"/>
    </visual>
    <collision>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
    </collision>
  </link>
  <joint name="middle_flexion" type="revolute">
    <parent link="palm"/>
    <child link="middle_proximal_link"/>
    <origin xyz="-0.0012008743 0.0828960623 0.0118294206" rpy="-0.02 0.06 -2.92246721"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
  </joint>
  <link name="middle_proximal_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.046"/>
      <inertia ixx="5.97202159e-06" ixy="0" ixz="0" iyy="1.38606333e-06" iyz="0" izz="5.97202159e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="middle_medial" type="revolute">
    <parent link="middle_proximal_link"/>
    <child link="middle_middle_link"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 -0.015"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="middle_flexion" multiplier="1" offset="0"/>
  </joint>
  <link name="middle_middle_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.026"/>
      <inertia ixx="3.37549046e-06" ixy="0" ixz="0" iyy="7.834271e-07" iyz="0" izz="3.37549046e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="middle_distal" type="revolute">
    <parent link="middle_middle_link"/>
    <child link="middle_tip"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="2" velocity="1.51552"/>
    <mimic joint="middle_flexion" multiplier="0.63694" offset="0"/>
  </joint>
  <link name="middle_tip">
    <inertial>
      <origin xyz="0 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.0135"/>
      <inertia ixx="9.5686502e-07" ixy="0" ixz="0" iyy="3.9538013e-07" iyz="0" izz="9.5686502e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="middle_pad" type="fixed">
    <parent link="middle_tip"/>
    <child link="middle_pad"/>
    <origin xyz="0.00674 -0.01638 0" rpy="0 0 -0.35"/>
  </joint>
  <link name="middle_pad">
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="0.0015"/>
      <inertia ixx="2.26875e-08" ixy="0" ixz="0" iyy="1.184375e-08" iyz="0" izz="1.184375e-08"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
      <material name="rh8d_pad"/>
    </visual>
    <collision>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
    </collision>
  </link>
  <joint name="ring_little_flexion" type="revolute">
    <parent link="palm"/>
    <child link="ring_proximal_link"/>
    <origin xyz="-0.0011171786 0.0818708881 -0.0130285291" rpy="0.06 -0.04 -2.92922802"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
  </joint>
  <link name="ring_proximal_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.046"/>
      <inertia ixx="5.97202159e-06" ixy="0" ixz="0" iyy="1.38606333e-06" iyz="0" izz="5.97202159e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="ring_medial" type="revolute">
    <parent link="ring_proximal_link"/>
    <child link="ring_middle_link"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 -0.015"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="ring_little_flexion" multiplier="1" offset="0"/>
  </joint>
  <link name="ring_middle_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.026"/>
      <inertia ixx="3.37549046e-06" ixy="0" ixz="0" iyy="7.834271e-07" iyz="0" izz="3.37549046e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="ring_distal" type="revolute">
    <parent link="ring_middle_link"/>
    <child link="ring_tip"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="2" velocity="1.51552"/>
    <mimic joint="ring_little_flexion" multiplier="0.63694" offset="0"/>
  </joint>
  <link name="ring_tip">
    <inertial>
      <origin xyz="0 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.0135"/>
      <inertia ixx="9.5686502e-07" ixy="0" ixz="0" iyy="3.9538013e-07" iyz="0" izz="9.5686502e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="ring_pad" type="fixed">
    <parent link="ring_tip"/>
    <child link="ring_pad"/>
    <origin xyz="0.00674 -0.01638 0" rpy="0 0 -0.35"/>
  </joint>
  <link name="ring_pad">
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="0.0015"/>
      <inertia ixx="2.26875e-08" ixy="0" ixz="0" iyy="1.184375e-08" iyz="0" izz="1.184375e-08"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
      <material name="rh8d_pad"/>
    </visual>
    <collision>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
    </collision>
  </link>
  <joint name="little_proximal" type="revolute">
    <parent link="palm"/>
    <child link="little_proximal_link"/>
    <origin xyz="-0.0031705239 0.0731417977 -0.0376310382" rpy="0.14 -0.17 -2.95156384"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="ring_little_flexion" multiplier="1" offset="0"/>
  </joint>
  <link name="little_proximal_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.046"/>
      <inertia ixx="5.97202159e-06" ixy="0" ixz="0" iyy="1.38606333e-06" iyz="0" izz="5.97202159e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="little_medial" type="revolute">
    <parent link="little_proximal_link"/>
    <child link="little_middle_link"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 -0.015"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.57" effort="2" velocity="2.37937"/>
    <mimic joint="ring_little_flexion" multiplier="1" offset="0"/>
  </joint>
  <link name="little_middle_link">
    <inertial>
      <origin xyz="0 -0.0129374866 0" rpy="0 0 0"/>
      <mass value="0.026"/>
      <inertia ixx="3.37549046e-06" ixy="0" ixz="0" iyy="7.834271e-07" iyz="0" izz="3.37549046e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0129374866 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0258749732"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="little_distal" type="revolute">
    <parent link="little_middle_link"/>
    <child link="little_tip"/>
    <origin xyz="0 -0.0258749732 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="2" velocity="1.51552"/>
    <mimic joint="ring_little_flexion" multiplier="0.63694" offset="0"/>
  </joint>
  <link name="little_tip">
    <inertial>
      <origin xyz="0 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.0135"/>
      <inertia ixx="9.5686502e-07" ixy="0" ixz="0" iyy="3.9538013e-07" iyz="0" izz="9.5686502e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.00725 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.008" length="0.0145"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="rh8d_shell"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0145 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="little_pad" type="fixed">
    <parent link="little_tip"/>
    <child link="little_pad"/>
    <origin xyz="0.00674 -0.01638 0" rpy="0 0 -0.35"/>
  </joint>
  <link name="little_pad">
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="0.0015"/>
      <inertia ixx="2.26875e-08" ixy="0" ixz="0" iyy="1.184375e-08" iyz="0" izz="1.184375e-08"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
      <material name="rh8d_pad"/>
    </visual>
    <collision>
      <origin xyz="0.001 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0055" length="0.002"/></geometry>
    </collision>
  </link>
</robot>
