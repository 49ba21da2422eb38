# A sweep on Kubernetes as an Indexed Job: pod K of N runs shard K/N of the
# spec (trials whose number is K mod N) on an embedded server in the pod
# and writes it to /results/shard-K on a shared volume; then
# sweep-merge.yaml joins the shards.
#
#   kubectl apply -f deploy/k8s/sweep-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/umwelt-sweep
#   kubectl apply -f deploy/k8s/sweep-merge.yaml
#
# The spec is one of the image's (/usr/local/share/umwelt/sweeps/*.txtpb);
# to run your own, mount it from a ConfigMap and change SPEC. To run the
# trials on the cluster's server instead, add `--server umwelt-server:50051`.
# Change N in both places (completions, parallelism and SHARDS) together.
# A failed pod is retried; it resumes its shard (--resume).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: umwelt-sweep-results
  labels:
    app.kubernetes.io/name: umwelt-sweep
spec:
  # Every pod of the Job writes its own directory on it at once.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: umwelt-sweep
  labels:
    app.kubernetes.io/name: umwelt-sweep
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    metadata:
      labels:
        app.kubernetes.io/name: umwelt-sweep
    spec:
      restartPolicy: OnFailure
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: shard
          image: umwelt:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: SPEC
              value: /usr/local/share/umwelt/sweeps/paper-rl.txtpb
            - name: SHARDS
              value: "4"
          # JOB_COMPLETION_INDEX is set by the Job controller (0 … N-1).
          command: ["/bin/sh", "-c"]
          args:
            - >-
              out=/results/shard-$JOB_COMPLETION_INDEX;
              if [ -d "$out" ]; then resume=--resume; else resume=; fi;
              exec umwelt sweep "$SPEC" --out "$out" --shard "$JOB_COMPLETION_INDEX/$SHARDS" $resume
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: results
              mountPath: /results
            - name: tmp
              mountPath: /tmp
            # The working directory, writable (the root file system is not).
            - name: work
              mountPath: /var/lib/umwelt
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: umwelt-sweep-results
        - name: tmp
          emptyDir: {}
        - name: work
          emptyDir: {}
