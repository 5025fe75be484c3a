from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Frame(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    BASE: _ClassVar[Frame]
    CAMERA: _ClassVar[Frame]

class Outcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OUTCOME_UNSPECIFIED: _ClassVar[Outcome]
    PICKED: _ClassVar[Outcome]
    FAILED: _ClassVar[Outcome]
    DROPPED: _ClassVar[Outcome]

class Kind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    KIND_UNSPECIFIED: _ClassVar[Kind]
    PICK: _ClassVar[Kind]
    WAIT: _ClassVar[Kind]
BASE: Frame
CAMERA: Frame
OUTCOME_UNSPECIFIED: Outcome
PICKED: Outcome
FAILED: Outcome
DROPPED: Outcome
KIND_UNSPECIFIED: Kind
PICK: Kind
WAIT: Kind

class Point(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ("x", "y", "z", "w")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    W_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    w: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., w: _Optional[float] = ...) -> None: ...

class Pose(_message.Message):
    __slots__ = ("position", "orientation")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    position: Point
    orientation: Quaternion
    def __init__(self, position: _Optional[_Union[Point, _Mapping]] = ..., orientation: _Optional[_Union[Quaternion, _Mapping]] = ...) -> None: ...

class CreateSessionRequest(_message.Message):
    __slots__ = ("session_id", "robot", "planner", "seed", "max_fruits", "camera", "planner_options")
    class PlannerOptionsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    MAX_FRUITS_FIELD_NUMBER: _ClassVar[int]
    CAMERA_FIELD_NUMBER: _ClassVar[int]
    PLANNER_OPTIONS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    robot: str
    planner: str
    seed: int
    max_fruits: int
    camera: Pose
    planner_options: _containers.ScalarMap[str, str]
    def __init__(self, session_id: _Optional[str] = ..., robot: _Optional[str] = ..., planner: _Optional[str] = ..., seed: _Optional[int] = ..., max_fruits: _Optional[int] = ..., camera: _Optional[_Union[Pose, _Mapping]] = ..., planner_options: _Optional[_Mapping[str, str]] = ...) -> None: ...

class SessionInfo(_message.Message):
    __slots__ = ("session_id", "planner", "arms_per_group", "last_seq", "resumed", "redirect")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    ARMS_PER_GROUP_FIELD_NUMBER: _ClassVar[int]
    LAST_SEQ_FIELD_NUMBER: _ClassVar[int]
    RESUMED_FIELD_NUMBER: _ClassVar[int]
    REDIRECT_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    planner: str
    arms_per_group: _containers.RepeatedScalarFieldContainer[int]
    last_seq: int
    resumed: bool
    redirect: str
    def __init__(self, session_id: _Optional[str] = ..., planner: _Optional[str] = ..., arms_per_group: _Optional[_Iterable[int]] = ..., last_seq: _Optional[int] = ..., resumed: _Optional[bool] = ..., redirect: _Optional[str] = ...) -> None: ...

class DetectRequest(_message.Message):
    __slots__ = ("session_id", "seq", "time_s", "frame", "positions")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    POSITIONS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seq: int
    time_s: float
    frame: Frame
    positions: _containers.RepeatedCompositeFieldContainer[Point]
    def __init__(self, session_id: _Optional[str] = ..., seq: _Optional[int] = ..., time_s: _Optional[float] = ..., frame: _Optional[_Union[Frame, str]] = ..., positions: _Optional[_Iterable[_Union[Point, _Mapping]]] = ...) -> None: ...

class DetectReply(_message.Message):
    __slots__ = ("seq", "fruit_ids")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    FRUIT_IDS_FIELD_NUMBER: _ClassVar[int]
    seq: int
    fruit_ids: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, seq: _Optional[int] = ..., fruit_ids: _Optional[_Iterable[int]] = ...) -> None: ...

class ReportRequest(_message.Message):
    __slots__ = ("session_id", "seq", "fruit_id", "arm_id", "outcome", "start_s", "end_s")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    FRUIT_ID_FIELD_NUMBER: _ClassVar[int]
    ARM_ID_FIELD_NUMBER: _ClassVar[int]
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    START_S_FIELD_NUMBER: _ClassVar[int]
    END_S_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seq: int
    fruit_id: int
    arm_id: int
    outcome: Outcome
    start_s: float
    end_s: float
    def __init__(self, session_id: _Optional[str] = ..., seq: _Optional[int] = ..., fruit_id: _Optional[int] = ..., arm_id: _Optional[int] = ..., outcome: _Optional[_Union[Outcome, str]] = ..., start_s: _Optional[float] = ..., end_s: _Optional[float] = ...) -> None: ...

class ReportReply(_message.Message):
    __slots__ = ("seq", "shift_s")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    SHIFT_S_FIELD_NUMBER: _ClassVar[int]
    seq: int
    shift_s: float
    def __init__(self, seq: _Optional[int] = ..., shift_s: _Optional[float] = ...) -> None: ...

class NextRequest(_message.Message):
    __slots__ = ("session_id", "seq", "group", "time_s")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    GROUP_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seq: int
    group: int
    time_s: float
    def __init__(self, session_id: _Optional[str] = ..., seq: _Optional[int] = ..., group: _Optional[int] = ..., time_s: _Optional[float] = ...) -> None: ...

class Waypoint(_message.Message):
    __slots__ = ("t_s", "x_m", "y_m", "z_m")
    T_S_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    Z_M_FIELD_NUMBER: _ClassVar[int]
    t_s: float
    x_m: float
    y_m: float
    z_m: float
    def __init__(self, t_s: _Optional[float] = ..., x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., z_m: _Optional[float] = ...) -> None: ...

class ArmTargets(_message.Message):
    __slots__ = ("arm_id", "waypoints")
    ARM_ID_FIELD_NUMBER: _ClassVar[int]
    WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    arm_id: int
    waypoints: _containers.RepeatedCompositeFieldContainer[Waypoint]
    def __init__(self, arm_id: _Optional[int] = ..., waypoints: _Optional[_Iterable[_Union[Waypoint, _Mapping]]] = ...) -> None: ...

class Assignment(_message.Message):
    __slots__ = ("seq", "kind", "group", "fruit_id", "arm_id", "decided_s", "start_s", "grasp_end_s", "place_end_s", "targets")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    GROUP_FIELD_NUMBER: _ClassVar[int]
    FRUIT_ID_FIELD_NUMBER: _ClassVar[int]
    ARM_ID_FIELD_NUMBER: _ClassVar[int]
    DECIDED_S_FIELD_NUMBER: _ClassVar[int]
    START_S_FIELD_NUMBER: _ClassVar[int]
    GRASP_END_S_FIELD_NUMBER: _ClassVar[int]
    PLACE_END_S_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    seq: int
    kind: Kind
    group: int
    fruit_id: int
    arm_id: int
    decided_s: float
    start_s: float
    grasp_end_s: float
    place_end_s: float
    targets: _containers.RepeatedCompositeFieldContainer[ArmTargets]
    def __init__(self, seq: _Optional[int] = ..., kind: _Optional[_Union[Kind, str]] = ..., group: _Optional[int] = ..., fruit_id: _Optional[int] = ..., arm_id: _Optional[int] = ..., decided_s: _Optional[float] = ..., start_s: _Optional[float] = ..., grasp_end_s: _Optional[float] = ..., place_end_s: _Optional[float] = ..., targets: _Optional[_Iterable[_Union[ArmTargets, _Mapping]]] = ...) -> None: ...

class StateRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class SessionState(_message.Message):
    __slots__ = ("session_id", "last_seq", "fruits", "picked", "remaining", "closed")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    LAST_SEQ_FIELD_NUMBER: _ClassVar[int]
    FRUITS_FIELD_NUMBER: _ClassVar[int]
    PICKED_FIELD_NUMBER: _ClassVar[int]
    REMAINING_FIELD_NUMBER: _ClassVar[int]
    CLOSED_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    last_seq: int
    fruits: int
    picked: int
    remaining: int
    closed: bool
    def __init__(self, session_id: _Optional[str] = ..., last_seq: _Optional[int] = ..., fruits: _Optional[int] = ..., picked: _Optional[int] = ..., remaining: _Optional[int] = ..., closed: _Optional[bool] = ...) -> None: ...

class CloseRequest(_message.Message):
    __slots__ = ("session_id", "seq")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seq: int
    def __init__(self, session_id: _Optional[str] = ..., seq: _Optional[int] = ...) -> None: ...

class CloseReply(_message.Message):
    __slots__ = ("seq",)
    SEQ_FIELD_NUMBER: _ClassVar[int]
    seq: int
    def __init__(self, seq: _Optional[int] = ...) -> None: ...

class Event(_message.Message):
    __slots__ = ("detect", "report", "next", "close")
    DETECT_FIELD_NUMBER: _ClassVar[int]
    REPORT_FIELD_NUMBER: _ClassVar[int]
    NEXT_FIELD_NUMBER: _ClassVar[int]
    CLOSE_FIELD_NUMBER: _ClassVar[int]
    detect: DetectRequest
    report: ReportRequest
    next: NextRequest
    close: CloseRequest
    def __init__(self, detect: _Optional[_Union[DetectRequest, _Mapping]] = ..., report: _Optional[_Union[ReportRequest, _Mapping]] = ..., next: _Optional[_Union[NextRequest, _Mapping]] = ..., close: _Optional[_Union[CloseRequest, _Mapping]] = ...) -> None: ...

class EventReply(_message.Message):
    __slots__ = ("detect", "report", "next", "close")
    DETECT_FIELD_NUMBER: _ClassVar[int]
    REPORT_FIELD_NUMBER: _ClassVar[int]
    NEXT_FIELD_NUMBER: _ClassVar[int]
    CLOSE_FIELD_NUMBER: _ClassVar[int]
    detect: DetectReply
    report: ReportReply
    next: Assignment
    close: CloseReply
    def __init__(self, detect: _Optional[_Union[DetectReply, _Mapping]] = ..., report: _Optional[_Union[ReportReply, _Mapping]] = ..., next: _Optional[_Union[Assignment, _Mapping]] = ..., close: _Optional[_Union[CloseReply, _Mapping]] = ...) -> None: ...
