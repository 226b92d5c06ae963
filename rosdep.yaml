# rosdep keys of the Python packages this workspace needs that no Debian/Ubuntu package provides
# (package.xml names them with the rosdep convention "<name>-pip"). Add this file as a rosdep source:
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-pi2aan.list
#   rosdep update && rosdep install --from-paths src -y
# The apt keys (python3-numpy, python3-zstandard, ...) are rosdep's own.
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-distributed-pip:
  debian:
    pip:
      packages: [distributed]
  ubuntu:
    pip:
      packages: [distributed]
python3-dask-jobqueue-pip:
  debian:
    pip:
      packages: [dask-jobqueue]
  ubuntu:
    pip:
      packages: [dask-jobqueue]
python3-bokeh-pip:
  debian:
    pip:
      packages: [bokeh]
  ubuntu:
    pip:
      packages: [bokeh]
python3-playwright-pip:
  debian:
    pip:
      packages: [playwright]
  ubuntu:
    pip:
      packages: [playwright]
python3-opensourceleg-pip:
  debian:
    pip:
      packages: [opensourceleg]
  ubuntu:
    pip:
      packages: [opensourceleg]
