"""The formats on disk, read and written: distance logs (one sensor or several), frame
logs, a run's sidecar, a study's trial folders, calibration tables, the ROS 2 messages a
frame becomes, and the helpers that keep them whole (CSV checks, the frame log written by
a helper process, a long log read ahead in another). Below the work done on them
(``avoidctl.analysis``) and above configuration, whose models a sidecar's stored files
become; nothing here computes a figure."""
