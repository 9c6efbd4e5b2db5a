# The landing pad of Castelo (2021), section 4.3: four DICT_4X4_1000 markers.
# Marker centres in the pad frame (x right, y up on the print), from eq. 4.2.
name: thesis
dictionary: DICT_4X4_1000
print_margin_m: 0.05
markers:
  - {id: 55,  side_m: 0.0599, center_xy_m: [0.06175, -0.06175]}
  - {id: 168, side_m: 0.0840, center_xy_m: [0.0738, -0.1367]}
  - {id: 227, side_m: 0.1470, center_xy_m: [-0.0735, -0.1053]}
  - {id: 946, side_m: 0.2069, center_xy_m: [0.0, 0.10345]}
