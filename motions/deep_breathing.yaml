name: deep_breathing
