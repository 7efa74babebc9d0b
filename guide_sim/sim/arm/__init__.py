"""The arm's motions: the one arm verb (``ArmMotion``), pointing (``PointAt``), beckoning
(``Beckon``), the pointing IK and gaze they solve with."""
