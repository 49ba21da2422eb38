# The step after deploy/k8s/sweep-job.yaml: joins /results/shard-0 …
# shard-(N-1) into /results/merged, as an unsharded run would have written
# it. Apply it once the sweep Job is complete:
#
#   kubectl wait --for=condition=complete --timeout=24h job/umwelt-sweep
#   kubectl apply -f deploy/k8s/sweep-merge.yaml
#   kubectl wait --for=condition=complete job/umwelt-sweep-merge
apiVersion: batch/v1
kind: Job
metadata:
  name: umwelt-sweep-merge
  labels:
    app.kubernetes.io/name: umwelt-sweep
spec:
  completions: 1
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: umwelt-sweep-merge
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: merge
          image: umwelt:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARDS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              set -e; dirs=; i=0;
              while [ "$i" -lt "$SHARDS" ]; do dirs="$dirs /results/shard-$i"; i=$((i + 1)); done;
              rm -rf /results/merged;
              exec umwelt merge --out /results/merged $dirs
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: umwelt-sweep-results
