# fireflyp CI: the smoke tier on every push and pull request, the full tier nightly.
# Both restore the venv (keyed by the lock) and the simulator cache (keyed by the
# lock and the HDL sources: compiled Verilator models, the converted MNIST data),
# and upload JUnit XML and the co-simulation's JSON as artifacts.
name: ci

on:
  push:
  pull_request:
  schedule:
    - cron: "17 3 * * *"        # nightly, full tier
  workflow_dispatch:
    inputs:
      tier:
        description: "smoke or test (the full default tier)"
        default: test

env:
  FIREFLYP_CACHE: ${{ github.workspace }}/.fireflyp-cache
  FIREFLYP_REQUIRE_SIMULATORS: "1"   # a missing simulator fails instead of skipping

jobs:
  tests:
    runs-on: ubuntu-24.04
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        id: python
        with:
          python-version: "3.11"
      - name: Simulators (Debian/Ubuntu packages)
        run: sudo apt-get update && sudo apt-get install -y iverilog verilator yosys
      - name: Restore the venv (keyed by the lock)
        uses: actions/cache@v4
        with:
          path: .venv
          # the full Python version: a venv's interpreter link breaks when the patch release moves
          key: venv-${{ runner.os }}-py${{ steps.python.outputs.python-version }}-${{ hashFiles('requirements.lock', 'setup.cfg', 'pyproject.toml') }}
      - name: Restore the simulator cache (keyed by the lock and the HDL)
        uses: actions/cache@v4
        with:
          path: ${{ env.FIREFLYP_CACHE }}
          key: sims-${{ runner.os }}-py${{ steps.python.outputs.python-version }}-${{ hashFiles('requirements.lock', 'hdl/**', 'cosim/**') }}
          restore-keys: sims-${{ runner.os }}-py${{ steps.python.outputs.python-version }}-
      - name: Tier
        id: tier
        run: |
          if [ "${{ github.event_name }}" = schedule ]; then echo "target=test" >> "$GITHUB_OUTPUT";
          elif [ "${{ github.event_name }}" = workflow_dispatch ]; then echo "target=${{ inputs.tier }}" >> "$GITHUB_OUTPUT";
          else echo "target=smoke" >> "$GITHUB_OUTPUT"; fi
      - name: make ${{ steps.tier.outputs.target }}
        run: make ${{ steps.tier.outputs.target }}
      - name: A co-simulation of a configuration, as another project would run it
        if: always()
        run: |
          mkdir -p build/junit
          echo '{"sizes": [5, 9, 4], "neurons": ["lif", "linear"]}' > build/ci-net.json
          echo '{"lanes": 4}' > build/ci-hw.json
          .venv/bin/fireflyp cosim --net build/ci-net.json --hw build/ci-hw.json --backend verilator --steps 8 \
            --json build/junit/cosim.json --junit build/junit/cosim.xml
      - name: Test summary (from the JUnit XML)
        if: always()
        run: |
          .venv/bin/python -m fireflyp.cosim.ci_report build/junit/*.xml | tee -a "$GITHUB_STEP_SUMMARY"
      - name: Upload JUnit XML and results
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: fireflyp-${{ steps.tier.outputs.target }}-results
          path: build/junit/

  wheel:
    # the package from its wheel alone, as a hardware engineer installs it: no extras,
    # no repository, only Icarus (.ci/wheel-check says what it runs)
    runs-on: ubuntu-24.04
    timeout-minutes: 20
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Icarus
        run: sudo apt-get update && sudo apt-get install -y iverilog bc
      - name: Build the wheel and sdist, install the wheel in a fresh venv, use it
        run: PYTHON=python .ci/wheel-check build/wheel-check
      - name: Upload the wheel and sdist
        uses: actions/upload-artifact@v4
        with:
          name: fireflyp-dist
          path: build/wheel-check/dist/
