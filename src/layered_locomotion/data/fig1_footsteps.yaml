# Footsteps of the paper's Fig. 1 experiment (from the authors' example):
# each swing lasts 1 s, each contact 3 s; the left foot lifts first at t = 1 s.
# Left steps forward by 0.2, 0.4, 0.2, 0.6 m, right by 0.4, 0.4, 0.4, 0.2 m,
# then both drift in -y by 0.12 m per step. Positions [m], times [s].
contacts:
  left_foot:
    - {position: [0, 0.08, 0.0], start: 0.0, end: 1.0}
    - {position: [0.2, 0.08, 0.0], start: 2.0, end: 5.0}
    - {position: [0.6, 0.08, 0.0], start: 6.0, end: 9.0}
    - {position: [0.8, 0.08, 0.0], start: 10.0, end: 13.0}
    - {position: [1.4, 0.08, 0.0], start: 14.0, end: 17.0}
    - {position: [1.4, -0.04, 0.0], start: 18.0, end: 21.0}
    - {position: [1.4, -0.16, 0.0], start: 22.0, end: 25.0}
    - {position: [1.4, -0.28, 0.0], start: 26.0, end: null}
  right_foot:
    - {position: [0, -0.08, 0.0], start: 0.0, end: 3.0}
    - {position: [0.4, -0.08, 0.0], start: 4.0, end: 7.0}
    - {position: [0.8, -0.08, 0.0], start: 8.0, end: 11.0}
    - {position: [1.2, -0.08, 0.0], start: 12.0, end: 15.0}
    - {position: [1.4, -0.08, 0.0], start: 16.0, end: 19.0}
    - {position: [1.4, -0.2, 0.0], start: 20.0, end: 23.0}
    - {position: [1.4, -0.32, 0.0], start: 24.0, end: 27.0}
    - {position: [1.4, -0.44, 0.0], start: 28.0, end: null}
