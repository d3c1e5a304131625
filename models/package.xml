<?xml version="1.0"?>
<package format="2">
  <name>drake_mm</name>
  <version>0.1.0</version>
  <description>
    Mobile manipulator of drake_mm: a Pioneer 3-AT-like skid-steer platform
    carrying a 3-DOF servo arm (yaw, pitch, pitch), after Andaluz et al. (2012).
  </description>
  <maintainer email="drake_mm@example.org">drake_mm</maintainer>
  <license>BSD-3-Clause</license>
</package>
