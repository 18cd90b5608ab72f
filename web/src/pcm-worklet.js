// Runs on the audio thread: hands the page 20 ms blocks of mono float PCM (the mean of the
// input channels) to stream to the server.
class PcmSender extends AudioWorkletProcessor {
  constructor() {
    super();
    this.size = Math.round(sampleRate / 50);
    this.block = new Float32Array(this.size);
    this.filled = 0;
  }
  process(inputs) {
    const input = inputs[0];
    if (!input || input.length === 0) return true;
    const n = input[0].length;
    for (let i = 0; i < n; ++i) {
      let sum = 0;
      for (let c = 0; c < input.length; ++c) sum += input[c][i];
      this.block[this.filled++] = sum / input.length;
      if (this.filled === this.block.length) {
        this.port.postMessage(this.block.buffer, [this.block.buffer]);
        this.block = new Float32Array(this.size); // the old one went with the message
        this.filled = 0;
      }
    }
    return true;
  }
}
registerProcessor('pcm-sender', PcmSender);
