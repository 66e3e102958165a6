"""Runs Zero123++ on one image in its own environment (executed by path; imports only its stack).

The steps are its README's and `gradio_app.py`'s (github.com/SUDO-AI-3D/zero123plus, commit 7d0315c):
the custom diffusers pipeline in float16, the Euler-ancestral scheduler with trailing timesteps, one
square RGBA condition image (the pipeline pastes it on grey), the 640 x 960 grid of six views saved.
"""

import argparse


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("image", help="the square RGBA condition image")
    p.add_argument("out", help="where the 640 x 960 grid of six views goes (PNG)")
    p.add_argument("--model", default="sudo-ai/zero123plus-v1.2")
    p.add_argument("--custom-pipeline", default="sudo-ai/zero123plus-pipeline")
    p.add_argument("--steps", type=int, default=28)
    p.add_argument("--guidance-scale", type=float, default=4.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cuda:0")
    a = p.parse_args(argv)

    import torch
    from diffusers import DiffusionPipeline, EulerAncestralDiscreteScheduler
    from PIL import Image

    pipeline = DiffusionPipeline.from_pretrained(a.model, custom_pipeline=a.custom_pipeline, torch_dtype=torch.float16)
    pipeline.scheduler = EulerAncestralDiscreteScheduler.from_config(pipeline.scheduler.config,
                                                                     timestep_spacing="trailing")
    pipeline.to(a.device)
    cond = Image.open(a.image)
    result = pipeline(cond, num_inference_steps=a.steps, guidance_scale=a.guidance_scale,
                      generator=torch.Generator(pipeline.device).manual_seed(a.seed)).images[0]
    result.save(a.out)


if __name__ == "__main__":
    main()
