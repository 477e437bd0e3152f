"""Benchmarks, kept out of the library's algorithms (docs/decisions.md D6): ``mkalpha bench``'s side-by-side
timings
(:mod:`mkalpha_mj.benchmarks.bench`), the sensor GA's DEAP twin it times against
(:mod:`mkalpha_mj.benchmarks.ga_deap`), and where a wheeled step goes
(:mod:`mkalpha_mj.benchmarks.wheeled_profile`, ``mkalpha bench --wheeled-profile FILE.md``)."""
