"""Robot descriptions (the schema: docs/robots.md). The library names no robot outside this
package and the robot adapters; the robot a scenario gets when it names none is this one."""

DEFAULT_ROBOT_FILE = "talos.yaml"
