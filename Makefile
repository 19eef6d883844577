# The course's commands. Two are all a user needs: `make lab` and `make test`.
# Every target first makes sure .venv exists and matches environment.txt.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
STAMP  := $(VENV)/.installed
PORT   ?= 8866

.PHONY: help setup lab test test-library test-notebooks bench notebooks exercises dashboard clean

help:
	@echo "make lab        set up .venv if needed and open JupyterLab on notebooks/"
	@echo "make test       set up .venv if needed and run every test (library, doctests, notebooks)"
	@echo "make bench      speed benchmarks, ratios measured in one process"
	@echo "make notebooks  re-execute and save the lessons and solutions"
	@echo "make exercises  regenerate exercises/ from solutions/ (never overwrites your edits)"
	@echo "make dashboard  serve the tuning dashboard with Voila on 127.0.0.1:$(PORT)"

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

setup: $(STAMP)

lab: setup
	$(BIN)/jupyter lab --notebook-dir=. --LabApp.news_url=None $(if $(CI),--no-browser,) \
		$(if $(filter 0,$(shell id -u)),--allow-root,) notebooks/00_start_here.ipynb

test: setup
	$(PY) tools/run_tests.py

bench: setup
	$(PY) tools/bench.py

notebooks: setup
	$(PY) tools/execute_notebooks.py notebooks solutions

exercises: setup
	$(PY) tools/make_exercises.py

dashboard: setup
	$(BIN)/voila --no-browser --Voila.ip=127.0.0.1 --port=$(PORT) notebooks/05_pid_tuning.ipynb

clean:
	rm -rf $(VENV) twolink_lib/__pycache__ tests/__pycache__ .hypothesis
