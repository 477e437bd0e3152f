"""The controller as C for the ATmega328: the generator, the header, the host build and templates."""
