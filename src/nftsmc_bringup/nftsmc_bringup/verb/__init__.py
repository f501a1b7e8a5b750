"""One module per verb of ``nftsmc``, in the manner of ros2cli's ``verb/`` packages.

Each module has ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``main(args)`` (the exit
status).  A verb imports the shared logic from :mod:`nftsmc_bringup.api`, never another
verb; what only it needs and is slow to import (rclpy, matplotlib, the analysis) is
imported inside ``main``, so ``nftsmc simulate`` starts no ROS.
"""
