# Two commands on a fresh machine: `make run` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint venv clean ros

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/python -m app run

# Optional: ROS 1 from Debian for a real Baxter and an OpenNI tracker (`--robot ros`, `--tracker ros`).
# Installs the packages (as root, or through sudo) and appends Debian's dist-packages to the venv's
# path with a .pth file: appended, so that the venv's own packages (numpy) win.
ROS_DEBS := python3-rospy python3-rosmaster python3-roslaunch python3-std-msgs python3-sensor-msgs \
	python3-geometry-msgs python3-trajectory-msgs python3-tf2-msgs python3-tf2-ros python3-genpy python3-genmsg
ros: $(STAMP)
	$(if $(filter 0,$(shell id -u)),,sudo) apt-get install -y -qq --no-install-recommends $(ROS_DEBS)
	$(BIN)/python -c "import site, pathlib; pathlib.Path(site.getsitepackages()[0], 'dressing_ros.pth').write_text('/usr/lib/python3/dist-packages\n')"
	$(BIN)/python -c "import rospy, sys; sys.path.insert(0, '.'); from app.ros.messages import generate; print('ROS ready:', rospy.__file__, generate())"

lint: $(STAMP)
	$(BIN)/ruff check app tests
	$(BIN)/ruff format --check app tests
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) build *.egg-info
