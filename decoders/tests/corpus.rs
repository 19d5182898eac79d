//! Every decoder of outside bytes (`arson_decoders`, the functions the cargo-fuzz targets
//! of `fuzz/` call) fed the seed corpus of `fuzz/corpus/` and a fixed number of mutations of each
//! seed (bits flipped, bytes cut, copied and inserted, from a fixed seed): a bounded fuzzing run
//! inside the suite, on the stable toolchain and without sanitizers. `scripts/fuzz.sh` runs the
//! same functions under libFuzzer for as long as it is given. A panic fails the test and names
//! the target and the input (written to a file).

use std::path::Path;

use arson_decoders::DECODERS;

/// Mutations of each seed.
const MUTANTS: usize = 1000;

/// A small deterministic generator (xorshift64*): the same mutations every run.
struct Mutator(u64);

impl Mutator {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    /// `seed` changed in one to four places.
    fn mutate(&mut self, seed: &[u8]) -> Vec<u8> {
        let mut v = seed.to_vec();
        for _ in 0..1 + self.below(4) {
            let at = self.below(v.len() + 1);
            match self.below(6) {
                0 if !v.is_empty() => {
                    let i = at.min(v.len() - 1);
                    v[i] ^= 1 << self.below(8);
                }
                1 => v.truncate(at),
                2 if !v.is_empty() => {
                    let from = self.below(v.len());
                    let len = self.below(64).min(v.len() - from);
                    let span: Vec<u8> = v[from..from + len].to_vec();
                    v.splice(at..at, span);
                }
                3 => {
                    let bytes: Vec<u8> =
                        (0..1 + self.below(8)).map(|_| self.next() as u8).collect();
                    v.splice(at..at, bytes);
                }
                4 if !v.is_empty() => {
                    // A byte that means something to a parser.
                    let special = b"{}[]\",:0-9e.\n#=<>";
                    let i = at.min(v.len() - 1);
                    v[i] = special[self.below(special.len())];
                }
                _ => {
                    let end = (at + self.below(16)).min(v.len());
                    v.drain(at..end);
                }
            }
        }
        v
    }
}

#[test]
fn every_decoder_survives_its_corpus_and_mutations_of_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus");
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for (name, decode) in DECODERS {
        let dir = root.join(name);
        let mut seeds: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .collect();
        seeds.sort();
        assert!(!seeds.is_empty(), "no seed in {}", dir.display());
        let mut m = Mutator(0x9E37_79B9_7F4A_7C15);
        for seed_path in &seeds {
            let seed = std::fs::read(seed_path).unwrap_or_else(|e| panic!("{e}"));
            let inputs = std::iter::once(seed.clone())
                .chain((0..MUTANTS).map(|_| m.mutate(&seed)))
                .enumerate();
            for (k, input) in inputs {
                let saved = out.path().join(format!("{name}-{k}"));
                let run = std::panic::catch_unwind(|| decode(&input));
                if run.is_err() {
                    std::fs::write(&saved, &input).unwrap_or_else(|e| panic!("{e}"));
                    let kept = std::env::temp_dir().join(format!("arson-{name}-crash-{k}"));
                    let _ = std::fs::copy(&saved, &kept);
                    panic!(
                        "{name}: input {k} (a mutation of {}) panicked; it is in {}",
                        seed_path.display(),
                        kept.display()
                    );
                }
            }
        }
    }
}
