# Standing among every prop type (wall in front, side wall, stairs behind, a slope, a table,
# a handrail): checks the world builder; the robot only stands.
name: stand_props
description: Standing with every world prop present.
duration_s: 2.0
station:
  props:
    - !Wall {distance: 0.6, height: 2.0, width: 1.5}
    - !SideWall {y_face: -0.6}
    - !Stairs {x_start: -1.6, step_height: 0.1, step_depth: 0.3, num_steps: 3}
    - !Slope {x_start: 1.2, angle_deg: 10.0}
    - !Table {x: 0.5, y: 0.9, height: 0.8}
    - !Handrail {y: 0.6, height: 0.9}
