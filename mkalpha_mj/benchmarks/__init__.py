"""Benchmarks, kept out of the library's algorithms (issue 11): ``mkalpha bench``'s side-by-side timings
(:mod:`mkalpha_mj.benchmarks.bench`) and the sensor GA's DEAP twin it times against
(:mod:`mkalpha_mj.benchmarks.ga_deap`)."""
