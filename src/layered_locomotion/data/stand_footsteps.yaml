# Both feet on the ground for the whole run (standing), feet 0.16 m apart.
contacts:
  left_foot:
    - {position: [0.0, 0.08, 0.0], start: 0.0, end: null}
  right_foot:
    - {position: [0.0, -0.08, 0.0], start: 0.0, end: null}
