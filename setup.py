"""The compiled IK kernel (src/palmpick/arm/_ik_c): the package's metadata is in pyproject.toml."""

from setuptools import Extension, setup

IK_C = "src/palmpick/arm/_ik_c"

setup(
    ext_modules=[
        Extension(
            "palmpick.arm._ik",
            sources=[f"{IK_C}/ik.c"],
            depends=[f"{IK_C}/ik_kernel.h", f"{IK_C}/ik_lane4.h"],
            # no errno and no trapping: sqrt, floor and the selects of the branch-free pass vectorise; the
            # results are IEEE's all the same (neither flag is -ffast-math)
            extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math", "-Wno-psabi"],
            extra_link_args=["-pthread"],
        )
    ]
)
