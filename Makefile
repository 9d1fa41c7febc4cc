# hexrun: build, test and run.  POSIX make friendly.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DSTAMP := $(VENV)/.installed-dev
# The light venv of the top of the gymnasium range (requirements-gym14.txt): the built wheel
# and the tests below, run from outside the source tree so the installed package is imported.
GVENV  := .venv-gym14
GPY    := $(GVENV)/bin/python
GSTAMP := $(GVENV)/.installed
WHEEL_DIR   := target/wheel
GYM14_TESTS := tests/test_envs.py tests/test_vector.py tests/test_reliability.py tests/test_packaging.py \
               tests/test_integrations.py tests/test_ids.py tests/test_layers.py

.PHONY: venv venv-dev venv-gym14 develop wheel test test-gym14 lint run clean

# The main job's dependencies (requirements.txt); `make test` adds requirements-dev.txt.
venv: $(STAMP)

# Reinstalls only when requirements.txt changes (torch is big: install once).
$(STAMP): requirements.txt
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --disable-pip-version-check -q -r requirements.txt
	touch $(STAMP)

venv-dev: $(DSTAMP)

$(DSTAMP): $(STAMP) requirements-dev.txt
	$(VPY) -m pip install --disable-pip-version-check -q -r requirements-dev.txt
	touch $(DSTAMP)

venv-gym14: $(GSTAMP)

$(GSTAMP): requirements-gym14.txt
	test -x $(GPY) || $(PYTHON) -m venv $(GVENV)
	$(GPY) -m pip install --disable-pip-version-check -q -r requirements-gym14.txt
	touch $(GSTAMP)

# maturin sets PYO3_BUILD_EXTENSION_MODULE/PYO3_CONFIG_FILE; a separate target
# dir keeps it from invalidating the plain `cargo test` build (and vice versa),
# so a rebuild without Rust changes takes ~3 s.
# Then the repository's training/ as the editable distribution hexrun-training (training/pyproject.toml),
# which declares its subcommands (hexrun train, evaluate, tune, bench --train) in the entry-point
# group hexrun.commands: the hexrun command finds them there (the wheel has none of them).
develop: venv
	VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH=$(CURDIR)/$(VENV)/bin:$$PATH \
		$(VENV)/bin/maturin develop --release --quiet --target-dir target/py
	$(VPY) -m pip install --disable-pip-version-check -q --no-deps -e training

# The wheel a user installs (same target dir as develop: only the packaging step is new).
wheel: venv venv-gym14
	rm -rf $(WHEEL_DIR)
	VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH=$(CURDIR)/$(VENV)/bin:$$PATH \
		$(VENV)/bin/maturin build --release --quiet --target-dir target/py --out $(WHEEL_DIR) --interpreter $(VPY)

# gymnasium 1.4 (the top of the range; .venv has 1.2.2, the bottom) on the installed wheel.
test-gym14: wheel
	$(GPY) -m pip install --disable-pip-version-check -q --no-deps --force-reinstall $(WHEEL_DIR)/*.whl
	$(GPY) -m pip check
	cd "$$(mktemp -d)" && $(CURDIR)/$(GPY) -c "import gymnasium, hexrun_gym; \
		assert 'site-packages' in hexrun_gym.__file__, hexrun_gym.__file__; \
		print('gymnasium', gymnasium.__version__, '| hexrun_gym from', hexrun_gym.__file__)" && \
		$(CURDIR)/$(GPY) -m pytest -q -p no:cacheprovider -rs $(addprefix $(CURDIR)/,$(GYM14_TESTS))

test: develop venv-dev
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --quiet
	cargo test --workspace --release
	$(VPY) -m pytest -q tests
	$(MAKE) --no-print-directory test-gym14

# Fixes what ruff can fix and formats the Python code.
lint: venv-dev
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

run: develop
	$(VPY) -m training.main

clean:
	rm -rf target $(VENV) $(GVENV)
