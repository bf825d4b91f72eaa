# The paper read literally: d_v from A_p as a circle and alpha = 1 (S = 0.030 m) instead
# of the calibrated alpha = 7.5 (S = 0.226 m); see docs/model.md#perimeter.
/**:
  ros__parameters:
    flow_area_factor: 1.0
