# Copies a calibration's two LUT files into TO with the cameras swapped (left <-> right).
file(MAKE_DIRECTORY ${TO})
file(COPY_FILE ${FROM}/lut_left.yaml ${TO}/lut_right.yaml)
file(COPY_FILE ${FROM}/lut_right.yaml ${TO}/lut_left.yaml)
