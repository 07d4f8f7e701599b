"""The render-views stage: the training views of every outfit, headless (pyrender)."""
