"""estimation — state estimation shared by the simulator and the services (numpy + filterpy).

The simulator filters every robot's GPS and IMU with :class:`PoseFilterBank`; the ``localize``
service runs the same :class:`PoseFilter` for a real robot.  Neither Zenoh nor pymunk is imported
here, so a robot's own software can use it as it is.
"""

from __future__ import annotations

from estimation.drive import DriveRamp
from estimation.kalman import PoseEstimate, PoseFilter, PoseFilterBank, PoseFilterParams

__all__ = ["DriveRamp", "PoseEstimate", "PoseFilter", "PoseFilterBank", "PoseFilterParams"]
