# generator=external: An outside generator (EscherNet, Zero123, ...) run as a command on a folder of views:
# generator=external generator.external.command='[python,my_gen.py,{in_dir},{out_dir}]' (docs/extending.md).
generator: external
