"""The plants a trial drives (the ``Plant`` protocol, kinematic and MuJoCo) and what stands
between their commands and the servos: the wall guard, the separation monitor, the visitor
body's tracking, contacts and the physics' validity."""
