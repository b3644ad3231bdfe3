"""MM-ABC: the mobile-manipulation policy trained on the engine's output.

A Qwen3-VL backbone with sparse DeepStack context feeds MM-APT, a two-stream (manipulation, body) action
transformer trained by flow matching on 64-step chunks of the masked 80-D canonical actions. It may import
`dataengine`'s loader and layout and nothing else of it. The model lands with its own issue.
"""
