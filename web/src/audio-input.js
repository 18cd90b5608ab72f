// What the page hears goes to the server: the microphone (with the browser's voice
// processing off, since it would eat the music) or a local music file that also plays.
// An AudioWorklet cuts 20 ms mono float blocks; a WebSocket carries them to /ws/audio.
export class AudioLink {
  constructor(url) {
    this.url = url;
    this.ctx = null;
    this.ws = null;
    this.node = null;
    this.source = null;
    this.sent = 0;
  }
  async start(makeSource) {
    this.stop();
    this.ctx = new AudioContext();
    await this.ctx.audioWorklet.addModule('pcm-worklet.js');
    this.node = new AudioWorkletNode(this.ctx, 'pcm-sender');
    this.ws = new WebSocket(this.url);
    this.ws.binaryType = 'arraybuffer';
    await new Promise((ok, fail) => { this.ws.onopen = ok; this.ws.onerror = () => fail(new Error('audio socket failed')); });
    this.ws.send(JSON.stringify({ rate: this.ctx.sampleRate, channels: 1, format: 'f32' }));
    this.node.port.onmessage = (e) => {
      // A socket that cannot keep up drops blocks here rather than buffering without bound.
      if (this.ws?.readyState === WebSocket.OPEN && this.ws.bufferedAmount < 1 << 20) { this.ws.send(e.data); ++this.sent; }
    };
    this.source = await makeSource(this.ctx);
    this.source.connect(this.node);
    // A node that reaches no destination is not pulled, and its worklet stops running:
    // end the chain in a silent gain.
    const mute = this.ctx.createGain();
    mute.gain.value = 0;
    this.node.connect(mute).connect(this.ctx.destination);
    await this.ctx.resume();
  }
  async microphone() {
    await this.start(async (ctx) => {
      const stream = await navigator.mediaDevices.getUserMedia({
        audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
      });
      this.stream = stream;
      return ctx.createMediaStreamSource(stream);
    });
  }
  async element(audio) {
    await this.start(async (ctx) => {
      const s = ctx.createMediaElementSource(audio);
      s.connect(ctx.destination); // heard as well as analysed
      return s;
    });
  }
  stop() {
    this.stream?.getTracks().forEach((t) => t.stop());
    this.stream = null;
    this.ws?.close();
    this.ctx?.close();
    this.ws = this.ctx = this.node = this.source = null;
  }
}
