"""ROS 2 Jazzy message definitions (fields only) for the types this package reads and writes.

The field lists of ros2/common_interfaces and ros2/rcl_interfaces (builtin_interfaces),
branch ``jazzy``, without their comments. rosbag2 embeds the definitions in the ros2msg
schema of every MCAP channel; readers parse the fields, so our schemas decode everywhere
rosbag2's do (they differ only in the comments).
"""

MSG_FILES: dict[str, str] = {}

MSG_FILES["builtin_interfaces/msg/Time"] = """\
int32 sec
uint32 nanosec
"""

MSG_FILES["std_msgs/msg/Header"] = """\
builtin_interfaces/Time stamp
string frame_id
"""

MSG_FILES["std_msgs/msg/Float64"] = """\
float64 data
"""

MSG_FILES["std_msgs/msg/Float32"] = """\
float32 data
"""

MSG_FILES["std_msgs/msg/Bool"] = """\
bool data
"""

MSG_FILES["std_msgs/msg/String"] = """\
string data
"""

MSG_FILES["std_msgs/msg/Float64MultiArray"] = """\
MultiArrayLayout  layout
float64[]         data
"""

MSG_FILES["std_msgs/msg/Float32MultiArray"] = """\
MultiArrayLayout  layout
float32[]         data
"""

MSG_FILES["std_msgs/msg/Int16MultiArray"] = """\
MultiArrayLayout  layout
int16[]           data
"""

MSG_FILES["std_msgs/msg/MultiArrayLayout"] = """\
MultiArrayDimension[] dim
uint32 data_offset
"""

MSG_FILES["std_msgs/msg/MultiArrayDimension"] = """\
string label
uint32 size
uint32 stride
"""

MSG_FILES["geometry_msgs/msg/Vector3"] = """\
float64 x
float64 y
float64 z
"""

MSG_FILES["geometry_msgs/msg/Vector3Stamped"] = """\
std_msgs/Header header
Vector3 vector
"""

MSG_FILES["geometry_msgs/msg/Twist"] = """\
Vector3  linear
Vector3  angular
"""

MSG_FILES["geometry_msgs/msg/TwistStamped"] = """\
std_msgs/Header header
Twist twist
"""

MSG_FILES["geometry_msgs/msg/Wrench"] = """\
Vector3  force
Vector3  torque
"""

MSG_FILES["geometry_msgs/msg/WrenchStamped"] = """\
std_msgs/Header header
Wrench wrench
"""

MSG_FILES["geometry_msgs/msg/Point"] = """\
float64 x
float64 y
float64 z
"""

MSG_FILES["geometry_msgs/msg/Quaternion"] = """\
float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""

MSG_FILES["geometry_msgs/msg/Pose"] = """\
Point position
Quaternion orientation
"""

MSG_FILES["geometry_msgs/msg/PoseWithCovariance"] = """\
Pose pose
float64[36] covariance
"""

MSG_FILES["geometry_msgs/msg/TwistWithCovariance"] = """\
Twist twist
float64[36] covariance
"""

MSG_FILES["nav_msgs/msg/Odometry"] = """\
std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
"""

MSG_FILES["sensor_msgs/msg/NavSatStatus"] = """\
int8 STATUS_UNKNOWN = -2
int8 STATUS_NO_FIX =  -1
int8 STATUS_FIX =      0
int8 STATUS_SBAS_FIX = 1
int8 STATUS_GBAS_FIX = 2
int8 status -2
uint16 SERVICE_UNKNOWN = 0
uint16 SERVICE_GPS =     1
uint16 SERVICE_GLONASS = 2
uint16 SERVICE_COMPASS = 4
uint16 SERVICE_GALILEO = 8
uint16 service
"""

MSG_FILES["sensor_msgs/msg/NavSatFix"] = """\
std_msgs/Header header
NavSatStatus status
float64 latitude
float64 longitude
float64 altitude
float64[9] position_covariance
uint8 COVARIANCE_TYPE_UNKNOWN = 0
uint8 COVARIANCE_TYPE_APPROXIMATED = 1
uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
uint8 COVARIANCE_TYPE_KNOWN = 3
uint8 position_covariance_type
"""

MSG_FILES["diagnostic_msgs/msg/KeyValue"] = """\
string key
string value
"""

MSG_FILES["diagnostic_msgs/msg/DiagnosticStatus"] = """\
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3
byte level
string name
string message
string hardware_id
KeyValue[] values
"""

MSG_FILES["diagnostic_msgs/msg/DiagnosticArray"] = """\
std_msgs/Header header
DiagnosticStatus[] status
"""
