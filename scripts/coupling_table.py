"""Print the README's coupling table: coupling on against off, on the fair metrics."""

from cpsim.compare import coupling_table, measure, verdicts

if __name__ == "__main__":
    results = measure()
    print(coupling_table(results))
    print()
    for name, row in verdicts(results).items():
        print(f"{name}: " + ", ".join(f"{k} {v}" for k, v in row.items()))
