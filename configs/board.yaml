# The default calibration board (`kickcap board --out board.png` draws it; `kickcap
# calibrate --board` reads a file like this one). A ChArUco board of 7 x 5 squares of
# 160 mm with 120 mm ArUco markers: 1120 x 800 mm, printed at 100 % on A0 paper
# (1189 x 841 mm) and mounted flat on foam board. That size is what 640x480 cameras
# 3.5-4 m away need: a marker then spans ~15-20 px. For a smaller studio (cameras within
# ~2 m), 7 x 5 squares of 80 mm (A2) are enough. After printing, measure a square with a
# ruler and put the measured length here: the rig's scale comes from this number.
# Fields: squares = [columns, rows]; square and marker side lengths in metres;
# dictionary = OpenCV's name of the ArUco dictionary (cv2.aruco.DICT_...).
squares: [7, 5]
square: 0.16
marker: 0.12
dictionary: DICT_4X4_50
