# Validate a converted dataset in N shards in parallel, then merge the partial reports into one verdict.
# Copy into .github/workflows/ of the repository that holds (or fetches) the dataset.
name: validate-shards
on:
  workflow_dispatch:
    inputs:
      dataset: {description: "path of the converted dataset", required: true}
jobs:
  shard:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        shard: [0, 1, 2, 3, 4, 5, 6, 7]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with: {python-version: "3.11"}
      - run: pip install "mmabc-dataengine"
      # exit 1 on a failed check is not the verdict yet: keep the partial report either way
      - run: dataengine-validate "${{ inputs.dataset }}" --shard ${{ matrix.shard }}/8 --json shard-${{ matrix.shard }}.json || true
      - uses: actions/upload-artifact@v4
        with: {name: "shard-${{ matrix.shard }}", path: "shard-${{ matrix.shard }}.json"}
  merge:
    needs: shard
    runs-on: ubuntu-latest
    steps:
      - uses: actions/setup-python@v5
        with: {python-version: "3.11"}
      - run: pip install "mmabc-dataengine"
      - uses: actions/download-artifact@v4
        with: {pattern: "shard-*", merge-multiple: true}
      - run: dataengine-validate merge shard-*.json --json report.json --junit junit.xml
      - uses: actions/upload-artifact@v4
        if: always()
        with: {name: report, path: "report.json\njunit.xml"}
