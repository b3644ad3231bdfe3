"""MM-ABC: the mobile-manipulation policy trained on the engine's output.

A Qwen3-VL backbone with sparse DeepStack context feeds MM-APT, a two-stream (manipulation, body) action
transformer trained by flow matching on 64-step chunks of the masked 80-D canonical actions. It may import
`dataengine`'s loader and layout and nothing else of it.

Modules: config (paper / tiny), backbone (checkpoint, taps), prompt (processor, tokens, pixels), mmapt
(context, blocks, mask), policy (flow loss, sampling), teacher (future-branch teachers), train (trainer,
checkpoints, DDP), inference, evaluate (held-out error against baselines), toy (the Section 3 study),
cli (`mmabc`).
"""
