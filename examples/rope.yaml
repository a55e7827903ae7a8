# bt-gasket calibrate-rope: the twin's rope fitted to rope_measurements.yaml
# use: bt-gasket run binary_plus --twin-params THIS_FILE (--twin-param wins)
# residual: twin minus measurement at the fitted value
source: examples/rope_measurements.yaml
twin_params:
  rope.mass:
    value: 0.065
    fitted_to: 'weighed: 65 g over 67.31 cm (96.57 g/m over the twin''s 67.31 cm)'
  rope.radius:
    value: 0.0065
    fitted_to: 'press-in force 0.205 N (10 cm piece, 12.7 mm groove): interference 0.150 mm over the twin''s
      6.350 mm half-groove'
    residual: 0.0
    residual_unit: N
  rope.young:
    value: 849100.0
    fitted_to: droop 1.12 cm at 10 cm, 5.04 cm at 15 cm, 12.09 cm at 20 cm (rms of the drops; EI 0.00119
      N m^2)
    residual: 0.0017
    residual_unit: cm
  rope.yield_curvature:
    value: 19.994
    fitted_to: 80.3 deg kept of 106 deg round a 12.7 mm pin
    residual: 0.0
    residual_unit: deg
