"""The loop's names: its topics (relative, remappable), the frame of its stamped messages and
the flags of ``controller_state``.  ROS-free; :mod:`nftsmc_ros.interface` builds the QoS and
codecs on them."""

__all__ = ['STATE', 'DISTURBANCE', 'ESTIMATE', 'COMMAND', 'CONTROLLER_STATE', 'CONFIG',
           'PLANT_STATUS', 'LIFECYCLE', 'REFERENCE', 'REFERENCE_STATE', 'FRAME_ID',
           'FLAG_SATURATED', 'FLAG_HELD', 'FLAG_NO_ESTIMATE', 'FLAG_HELD_ESTIMATE']

STATE, DISTURBANCE, ESTIMATE = 'state', 'disturbance', 'estimate'
COMMAND, CONTROLLER_STATE = 'command', 'controller_state'
CONFIG = 'config'
PLANT_STATUS = 'plant_status'
LIFECYCLE = 'lifecycle'      # latched: each loop node's lifecycle state (docs/nodes.md)
REFERENCE = 'reference'      # setpoints for x1, std_msgs/Float64 (reference: topic)
REFERENCE_STATE = 'reference_state'     # what the controller tracked, per sample
FRAME_ID = 'nftsmc_state'     # header.frame_id of every stamped output

# controller_state flags (angular.z, a small integer stored as a double).
FLAG_SATURATED = 1      # |u| was clipped to u_max
FLAG_HELD = 2           # the law gave a non-finite u; u_(k-1) was held
FLAG_NO_ESTIMATE = 4    # the law ran with d̂ ≡ 0
FLAG_HELD_ESTIMATE = 8  # the observer was silent: the law ran on its last estimate
