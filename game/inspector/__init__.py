"""The live inspector of ``arakne play`` (F1): a panel model (``model``, headless, tested),
its plot history (``history``) and the ImGui drawing (``panel``, ``overlay``)."""
