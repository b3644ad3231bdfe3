"""Source adapters: one reader per format (ROS1/ROS2 bags, MCAP, HDF5, LeRobot, zarr).

A reader turns source files into raw episodes (named streams of int64 nanosecond timestamps and values,
images as lazy references) and knows nothing of a contract's semantics. This package imports no other
project package; `dataengine` owns the registry that maps a contract's `source.format` to a reader.
The readers land with the adapters issue.
"""
