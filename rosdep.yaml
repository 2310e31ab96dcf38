# rosdep keys of the workspace's pip-only dependencies: Python packages that the code imports and that
# rosdistro's rosdep/python.yaml has no key for (checked by tests/workspace/test_workspace_dependencies.py; the
# versions are pinned in requirements.txt). To let `rosdep install --from-paths src` resolve them:
#
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-eh-stack.list
#   rosdep update
#
# The other pip-only imports have rosdistro keys: rosbags (python3-rosbags-pip) and mcap_ros2
# (mcap-ros2-support, tests only).
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-backports-zstd-pip:
  debian:
    pip:
      packages: [backports.zstd]
  ubuntu:
    pip:
      packages: [backports.zstd]
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-websockets-pip:
  debian:
    pip:
      packages: [websockets]
  ubuntu:
    pip:
      packages: [websockets]
python3-urdfdom-py:
  debian:
    pip:
      packages: [urdfdom-py]
  ubuntu:
    pip:
      packages: [urdfdom-py]
# eh-bag season (eh_bag.season): the Dask cluster and the runs table. rosdistro's python.yaml has no
# key for dask, distributed or pyarrow (looked up 2026-12-21); the names are those of Debian's packages.
python3-dask:
  debian:
    pip:
      packages: [dask]
  ubuntu:
    pip:
      packages: [dask]
python3-distributed:
  debian:
    pip:
      packages: [distributed]
  ubuntu:
    pip:
      packages: [distributed]
python3-pyarrow-pip:
  debian:
    pip:
      packages: [pyarrow]
  ubuntu:
    pip:
      packages: [pyarrow]
