# Every target creates .venv (Python 3.12) first if it is missing; `setup` is quick when nothing changed.
PYTHON ?= python3.12
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE ?= 1

.PHONY: setup test lint format demo bench clean

setup: $(STAMP)

# FFmpeg 5 shared libraries let torchcodec decode the dataset videos; without them (not root, no apt)
# LeRobot falls back to PyAV, which works but is slower and logs a long warning.
FFMPEG_LIBS := libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8 libswscale6 libswresample4

$(STAMP): pyproject.toml envs/pyproject.toml Makefile
	@if ! ldconfig -p | grep -q libavutil.so.57 && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "installing FFmpeg libraries for torchcodec"; \
		(apt-get update -qq && apt-get install -y -qq --no-install-recommends $(FFMPEG_LIBS)) >/dev/null 2>&1 \
			|| echo "FFmpeg libraries not installed: video decoding falls back to PyAV"; \
	fi
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]' -e 'envs[lerobot]'
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest -q -ra tests

lint: setup
	$(BIN)/ruff check src envs/src tests benchmarks examples
	$(BIN)/ruff format --check src envs/src tests benchmarks examples

format: setup
	$(BIN)/ruff format src envs/src tests benchmarks examples
	$(BIN)/ruff check --fix src envs/src tests benchmarks examples

demo: setup
	$(BIN)/python examples/demo.py

bench: setup
	$(BIN)/python benchmarks/run_benchmark.py --profile $(or $(PROFILE),cpu) $(if $(POLICIES),--policies $(POLICIES))

clean:
	rm -rf $(VENV) outputs
