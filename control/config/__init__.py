"""The project's YAML files: one declarative schema (:mod:`control.config.schema`) and one loader per file kind.

- :mod:`control.config.mockup`: the mock-up and controller config (``load_mockup``), what ``ident fit`` writes;
- :mod:`control.config.robot`: the robot's limits and measured servo response (``load_robot_limits``);
- :mod:`control.config.scenario`: the simulator scenarios (``load_scenario``);
- :mod:`control.config.files`: the atomic writers; :mod:`control.config.reference`: the generated reference page.

Every loader takes a path or a mapping and checks it against its schema: an unknown key at any depth, a wrong shape
or an out-of-range value raises :class:`ConfigError` naming the file, the key path, what is wrong and how to fix it,
before anything moves. The names below are the package's public ones.
"""

from configs import CONFIG_DIR, SCENARIO_DIR
from control.config.errors import ConfigError, ConfigSource
from control.config.files import write_text_atomic, write_yaml_atomic
from control.config.mockup import (DEFAULT_MOCKUP, INFORMATIONAL_SECTIONS, MAX_PAYLOAD_KG, PAPER_RATE_HZ,
                                   PUSH_PHASE_SOURCES, RATE_TOLERANCE, ControllerParams, MockupConfig,
                                   PushPhaseOptions, controller_over, controller_to_dict, load_mockup, mockup_to_dict,
                                   partial_body, sensor_correction_to_dict)
from control.config.robot import (DEFAULT_ROBOT, SERVO_AXES, SERVO_RESPONSE_KEY, ServoResponse, load_robot_limits,
                                  load_servo_response, servo_response_of_text, with_servo_response)
from control.config.scenario import (CHASER_THEN, DEFAULT_SCENARIO, ENGINES, FAULT_TYPES, MAX_SERVO_EXTRA_DELAY_S,
                                     MAX_WRENCH_SKEW_S, TICK_S, WRENCH_AXES, ArmModel, ChaserParams, Fault, PayloadChange, Push,
                                     Scenario, SensorArtefactParams, SensorModel, ServoTruth, check_arm_stability,
                                     load_scenario)

__all__ = [
    "CONFIG_DIR", "SCENARIO_DIR", "ConfigError", "ConfigSource", "write_text_atomic", "write_yaml_atomic",
    "DEFAULT_MOCKUP", "INFORMATIONAL_SECTIONS", "MAX_PAYLOAD_KG", "PAPER_RATE_HZ", "PUSH_PHASE_SOURCES",
    "RATE_TOLERANCE", "ControllerParams", "MockupConfig", "PushPhaseOptions", "controller_over",
    "controller_to_dict", "load_mockup", "mockup_to_dict", "partial_body", "sensor_correction_to_dict",
    "DEFAULT_ROBOT", "SERVO_AXES", "SERVO_RESPONSE_KEY", "ServoResponse", "load_robot_limits", "load_servo_response",
    "servo_response_of_text", "with_servo_response",
    "CHASER_THEN", "ChaserParams", "DEFAULT_SCENARIO", "ENGINES", "FAULT_TYPES", "MAX_SERVO_EXTRA_DELAY_S", "MAX_WRENCH_SKEW_S", "TICK_S",
    "WRENCH_AXES", "ArmModel", "Fault", "PayloadChange", "Push", "Scenario", "SensorArtefactParams", "SensorModel",
    "ServoTruth", "check_arm_stability", "load_scenario",
]
