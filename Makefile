# cpt — make targets. Each bootstraps what it needs on a fresh clone and is idempotent.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
BUILD  := build
PKGS   := cpt_ros cpt_sim cpt_behaviors cpt_declare cpt_peers cpt_vision cpt_viz cpt_mission cpt_bag cpt_experiments cpt_gym cpt_bringup
MSGS   := $(wildcard src/cpt_interfaces/msg/*.msg)
# tf2_msgs/TFMessage, built only where tf2_msgs is missing (scripts/build_interfaces.sh)
TF2    := vendor/tf2_msgs/CMakeLists.txt vendor/tf2_msgs/package.xml vendor/tf2_msgs/msg/TFMessage.msg
# pytest-xdist workers of make check / make test: 3 on these 2 cores, since a quarter of a test's time is
# spent waiting (on DDS, a child process, a condition), not computing: make test 12:07 -> 10:36 idle
WORKERS ?= 3
# A ROS domain of its own per `make test` run (PID-derived), and discovery on this host only.
TEST_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$$(( $$$$ % 90 + 110 ))

.PHONY: setup run check test bench results lint docs lock clean colcon

setup: $(VENV)/.packages

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.deps: requirements.txt constraints.txt | $(BIN)/python
	$(BIN)/pip install --quiet --disable-pip-version-check -c constraints.txt -r requirements.txt
	@touch $@

$(VENV)/.interfaces: $(VENV)/.deps src/cpt_interfaces/CMakeLists.txt src/cpt_interfaces/package.xml $(MSGS) $(TF2) scripts/build_interfaces.sh
	scripts/build_interfaces.sh $(VENV) $(BUILD)/cpt_interfaces
	@touch $@

$(VENV)/.packages: $(VENV)/.interfaces src/package_setup.py $(foreach p,$(PKGS),src/$(p)/setup.py src/$(p)/setup.cfg src/$(p)/package.xml)
	$(BIN)/pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach p,$(PKGS),-e src/$(p))
	$(BIN)/python scripts/warm_kernels.py
	@touch $@

# The main job: one full paper-scenario mission through the ROS graph (the mission's nodes composed
# in one process, as `cpt launch` runs them by default; lockstep); prints the mission JSON and where
# the node logs are.
run: setup
	@$(BIN)/cpt --version
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/cpt launch --scenario paper --seed 1 --json

# The ROS-free tier: every test not marked `graph` (conftest.py marks a test that uses a ROS fixture;
# there a ROS context is an error), in a few minutes; `make test` is the whole suite (CI runs it).
# --dist worksteal: a worker that runs dry takes half the other's queue, so both stay busy to the end
# (xdist's default load scheduling left one idle for the last 1-2 minutes: 6:00 -> 4:15..4:55).
check: setup
	$(TEST_ENV) $(BIN)/python -m pytest -q -n $(WORKERS) --dist worksteal --durations=15 -m "not graph" $(PYTEST_ARGS) tests src

# $(WORKERS) pytest-xdist workers: each graph module on one worker (conftest.py groups it), as many modules
# side by side on domains of their own; longest first by tests/durations.json (conftest.py), the short tests
# fill in; --no-loadscope-reorder: xdist would otherwise reorder the modules by how many tests they
# hold. PYTEST_ARGS: more pytest options (--write-durations refreshes that file).
test: setup
	$(TEST_ENV) $(BIN)/python -m pytest -q -n $(WORKERS) --durations=15 --dist loadgroup --no-loadscope-reorder $(PYTEST_ARGS) tests src

bench: setup
	$(BIN)/cpt bench

# Every figure the README and the manual quote: results/<name>.json + figures, then their marked sections
# (about an hour on 2 idle cores; `cpt results --only NAME` for one, `--list` for all)
results: setup
	$(BIN)/cpt results

# Build the whole tree with colcon into the scratch prefix build/colcon (against the venv's ROS
# wheels) and check that install works on its own; see docs/toolchain.md. Leaves .venv alone.
colcon: setup
	scripts/colcon_build.sh $(VENV) $(BUILD)/colcon

lint: setup
	$(BIN)/ruff check src tests examples

# The manual (docs/, mkdocs.yml) as a site in build/site; --strict: any warning (a broken link or
# anchor, a page outside the nav) fails the build. Needs only the pinned dependencies. (NO_MKDOCS_2_WARNING:
# the theme's end-of-life banner, printed on every build; mkdocs 1.6 and material 9 are pinned.)
docs: $(VENV)/.deps
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --site-dir $(BUILD)/site

# Re-pin every dependency from requirements.txt in a scratch venv (needs the package index).
lock:
	rm -rf $(BUILD)/lockvenv && $(PYTHON) -m venv $(BUILD)/lockvenv
	$(BUILD)/lockvenv/bin/pip install --quiet -r requirements.txt
	{ echo "# Exact versions of every Python package cpt installs (pip freeze of a fresh make setup)."; \
	  echo "# Regenerate: make lock (then review the diff)."; \
	  $(BUILD)/lockvenv/bin/pip freeze --all | grep -v '^pip=='; } > constraints.txt

clean:
	rm -rf $(VENV) $(BUILD) .pytest_cache
