<?xml version="1.0"?>
<!-- A package folder, so that package://cellc_arm/... paths resolve the way
     ROS tools resolve them. -->
<package format="2">
  <name>cellc_arm</name>
  <version>0.1.0</version>
  <description>A six-joint arm of the UR10's size, written for cellc's examples and tests.</description>
  <maintainer email="cellc@example.invalid">cellc</maintainer>
  <license>MIT</license>
</package>
