# arduino-cli's sketch project file: `arduino-cli compile` in firmware/mkalpha builds for the Uno
# (ATmega328P). The controller header is generated: use `make -C firmware arduino-cli`, which
# exports it and puts it on the include path.
default_fqbn: arduino:avr:uno
